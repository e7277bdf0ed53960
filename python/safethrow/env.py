"""``safethrow/Throw-v0``: the one-step throwing task. ``reset`` draws a scene (basket, 0–5
obstacles), ``step`` throws once with four kernel parameters in [-1, 1] and ends the episode,
with the same reward, success and collision as ``safethrow episode``."""
from __future__ import annotations

import os

import gymnasium as gym
import numpy as np

from . import _native, spaces
from .seeds import draw


def outcome_info(raw: dict) -> dict:
    """The Rust outcome as an info dict: scalars as Python numbers, points as float64 arrays."""
    info = {k: v for k, v in raw.items() if k not in ("reward", "release")}
    for k in ("landing", "final_pos"):
        info[k] = np.asarray(info[k], dtype=np.float64)
    rel = raw["release"]
    info["release"] = {"t": rel["t"], "pos": np.asarray(rel["pos"], np.float64), "vel": np.asarray(rel["vel"], np.float64)}
    return info


class ThrowEnv(gym.Env):
    """Arguments: ``object`` (milk, banana, coke_can, sneaker), ``obstacles`` (0–5, or "mixed":
    0–5 drawn per scene), ``repr`` ("epr" or "pfr"), ``grid`` (the PFR grid side M; default: the
    config's, 15), ``config`` (a safethrow JSON config file, or a run folder's config.json, read as
    ``safethrow eval --run`` reads it; default: the built-in defaults),
    ``randomize_object`` (draw the object's mass, size, centre of mass and friction anew each reset
    from the config's ``object_randomization`` ranges, as ``safethrow train`` does with them; the
    draw follows the scene seed; default off, as for evaluation).

    Observations: EPR a float32 vector of 13 + 6K values; PFR a dict with ``grid`` (1, M, M) and
    ``proprio`` (the values the config's ``pfr.state`` puts beside the grid: by default the paper's
    13, the kernel block, object and basket positions and their distances). ``info`` after the step:
    ``success``, ``landed``, ``collision``, ``valid`` (False when MuJoCo warned: such a throw is not
    physics), ``landing`` (first touch after release), ``final_pos``, ``release`` (t, pos, vel),
    ``d_g``, ``end`` (why the simulation stopped), ``obstacles``, ``scene_seed``."""

    metadata = {"render_modes": []}

    def __init__(self, object: str = "milk", obstacles=3, repr: str = "epr", grid: int | None = None, config: str | os.PathLike | None = None, randomize_object: bool = False):
        super().__init__()
        self.repr = spaces.check_repr(repr)
        cfg = None if config is None else os.fspath(config)
        self._native = _native.Env(object, spaces.obstacles_arg(obstacles), repr, grid, cfg, bool(randomize_object))
        self.grid = self._native.grid
        self.observation_space = spaces.observation_space(repr, self._native.obs_dim, self.grid)
        self.action_space = spaces.action_space()
        self._obs = None
        self._ready = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        scene_seed = int(seed) if seed is not None else draw(self.np_random)
        row = self._native.reset(scene_seed)
        self._obs = self._format(row)
        self._ready = True
        return self._copy_obs(), {"scene_seed": scene_seed, "obstacles": self._native.episode_obstacles}

    def step(self, action):
        if not self._ready:
            raise _native.SafethrowError("step after the episode ended (an episode is one throw): call reset() first")
        a = spaces.action_rows(action, 1)[0]
        raw = self._native.step(a.tolist())
        self._ready = False
        return self._copy_obs(), float(raw["reward"]), True, False, outcome_info(raw)

    def scene(self) -> dict:
        """The current scene: ``basket`` (floor centre) and ``obstacles`` (centre, half_size)."""
        return self._native.scene()

    def _format(self, row: np.ndarray):
        obs = spaces.split_rows(row[None, :], self.repr, self.grid)
        return obs[0] if self.repr == "epr" else {k: v[0] for k, v in obs.items()}

    def _copy_obs(self):
        return self._obs.copy() if self.repr == "epr" else {k: v.copy() for k, v in self._obs.items()}
