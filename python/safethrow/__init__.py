"""safethrow for Python: the one-step throwing task of the Rust simulator as a Gymnasium
environment (``gymnasium.make("safethrow/Throw-v0", ...)``), a Gymnasium vector environment and a
Stable-Baselines3 ``VecEnv`` stepped on Rust threads, the paper's CNN as an SB3 features
extractor (``safethrow.sb3``), and trained policies as numpy actors (``safethrow.policy``).

The task itself (scenes, kernel, physics, reward, observations) is the Rust library's; the
extension module loads libmujoco and the MJCF from the clone it was built in.
"""
import gymnasium

from ._native import OBJECTS, MujocoError, MujocoWarning, SafethrowError
from .env import ThrowEnv

__all__ = ["OBJECTS", "MujocoError", "MujocoWarning", "SafethrowError", "ThrowEnv"]

ENV_ID = "safethrow/Throw-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="safethrow.env:ThrowEnv")
