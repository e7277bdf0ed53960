"""Stable-Baselines3 over the Rust simulator: ``ThrowVecEnv`` (an SB3 ``VecEnv`` stepping its
environments on Rust threads; SB3's own convention of same-step reset with
``info["terminal_observation"]``), ``PfrCnn`` (the paper's CNN as a features extractor for the
PFR dict observation) and ``load_actor`` (a safethrow ``policy.safetensors`` into an SB3 actor).
Needs ``pip install stable-baselines3`` (and torch)."""
from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces as gym_spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv
from torch import nn

from .policy import PAPER_ENCODER, map_sides, read_policy
from .vector import Batched


class ThrowVecEnv(VecEnv):
    """Arguments as ``safethrow.vector.ThrowVectorEnv``. Every step ends every episode; ``seed(S)``
    makes the next reset throw sub-environment i at scene S + i."""

    render_mode = None

    def __init__(self, num_envs: int, object: str = "milk", obstacles=3, repr: str = "epr", grid: int | None = None, config=None, threads: int | None = None, randomize_object: bool = False):
        self._b = Batched(num_envs, object, obstacles, repr, grid, config, threads, randomize_object)
        super().__init__(num_envs, self._b.single_observation_space, self._b.single_action_space)
        self._actions = None

    def reset(self):
        rows = self._b.reset(list(self._seeds))
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{"scene_seed": int(s)} for s in self._b.scene_seeds]
        return self._b.obs(rows)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        finished_rows, finished_seeds, out = self._b.step(self._actions)
        infos = []
        for i in range(self.num_envs):
            infos.append(
                {
                    "terminal_observation": self._b.single_obs(finished_rows, i),
                    "TimeLimit.truncated": False,
                    "success": bool(out["success"][i]),
                    "is_success": bool(out["success"][i]),
                    "landed": bool(out["landed"][i]),
                    "collision": bool(out["collision"][i]),
                    "valid": bool(out["valid"][i]),
                    "scene_seed": int(finished_seeds[i]),
                }
            )
        self.reset_infos = [{"scene_seed": int(s)} for s in self._b.scene_seeds]
        return self._b.obs(self._b.rows), out["reward"].astype(np.float32), np.ones(self.num_envs, dtype=bool), infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list:
        if attr_name == "render_mode":
            return [None for _ in self._get_indices(indices)]
        raise AttributeError(f"ThrowVecEnv sub-environments have no attribute '{attr_name}'")

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        raise AttributeError(f"ThrowVecEnv sub-environments live in Rust: '{attr_name}' cannot be set")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        raise AttributeError(f"ThrowVecEnv sub-environments live in Rust: no method '{method_name}'")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list:
        return [False for _ in self._get_indices(indices)]


class PfrCnn(BaseFeaturesExtractor):
    """The PFR encoder of a safethrow network spec, by default the paper's: grid (1, M, M) →
    conv16 3×3 → ReLU → conv32 3×3 → ReLU → flatten → Linear 256 → ReLU, concatenated with the
    values beside the grid (``proprio``: 13 by default, 269 features). ``channels`` and
    ``features`` give other layers (``encoder`` in a spec). Use with ``MultiInputPolicy`` and
    ``policy_kwargs=dict(features_extractor_class=PfrCnn)``."""

    def __init__(self, observation_space: gym_spaces.Dict, channels=tuple(PAPER_ENCODER["channels"]), features: int = PAPER_ENCODER["features"], kernel: int = PAPER_ENCODER["kernel"]):
        side = observation_space["grid"].shape[-1]
        extra = observation_space["proprio"].shape[0]
        super().__init__(observation_space, features_dim=features + extra)
        self.convs = nn.ModuleList()
        c_in = 1
        for c in channels:
            self.convs.append(nn.Conv2d(c_in, c, kernel))
            c_in, side = c, side - (kernel - 1)
        self.dense = nn.Linear(c_in * side * side, features)

    def forward(self, obs: dict) -> torch.Tensor:
        h = obs["grid"]
        for conv in self.convs:
            h = torch.relu(conv(h))
        f = torch.relu(self.dense(h.flatten(1)))
        return torch.cat([f, obs["proprio"]], dim=1)


# Layouts: safethrow stores every dense weight as [in, out] (torch: weight.T); a convolution as
# [(ky·3 + kx)·in + c, out] (its NHWC im2col columns; torch: [out, in, ky, kx]); the dense layer
# after the convolutions reads the feature map flattened as (y, x, c), torch flattens (c, y, x).


def linear_to_torch(w: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(w.T))


def conv_to_torch(w: np.ndarray, cin: int) -> torch.Tensor:
    """[(ky·3 + kx)·in + c, out] → [out, in, ky, kx]."""
    k2, out = w.shape[0] // cin, w.shape[1]
    k = int(round(k2**0.5))
    return torch.from_numpy(np.ascontiguousarray(w.reshape(k, k, cin, out).transpose(3, 2, 0, 1)))


def dense_after_conv_to_torch(w: np.ndarray, s2: int, channels: int) -> torch.Tensor:
    """Rows in (y, x, c) order → a torch weight [out, c·y·x] for torch's (c, y, x) flatten."""
    out = w.shape[1]
    return torch.from_numpy(np.ascontiguousarray(w.reshape(s2, s2, channels, out).transpose(3, 2, 0, 1).reshape(out, -1)))


def actor_state_dict(path) -> dict:
    """A safethrow policy file as the state dict of an SB3 SAC/TD3 ``Actor`` (features extractor
    ``PfrCnn`` for PFR, ``FlattenExtractor`` for EPR; ``net_arch`` the policy's hidden sizes)."""
    spec, t = read_policy(path)
    sd = {}
    n_hidden = len(spec["hidden"])
    # Per hidden layer the Sequential holds Linear, (LayerNorm,) ReLU.
    stride = 3 if spec.get("layer_norm") else 2
    tensor = lambda name: torch.from_numpy(t[name].copy())
    for i in range(n_hidden):
        sd[f"latent_pi.{stride * i}.weight"] = linear_to_torch(t[f"actor.latent_pi.{i}.weight"])
        sd[f"latent_pi.{stride * i}.bias"] = tensor(f"actor.latent_pi.{i}.bias")
        if spec.get("layer_norm"):
            sd[f"latent_pi.{stride * i + 1}.weight"] = tensor(f"actor.latent_pi.{i}.norm.weight")
            sd[f"latent_pi.{stride * i + 1}.bias"] = tensor(f"actor.latent_pi.{i}.norm.bias")
    if spec["algo"] == "sac":
        for name in ("mu", "log_std"):
            sd[f"{name}.weight"] = linear_to_torch(t[f"actor.{name}.weight"])
            sd[f"{name}.bias"] = tensor(f"actor.{name}.bias")
    else:
        # TD3/DDPG's SB3 actor is one nn.Sequential: hidden layers, the output layer, tanh.
        sd = {k.replace("latent_pi.", "mu."): v for k, v in sd.items()}
        sd[f"mu.{stride * n_hidden}.weight"] = linear_to_torch(t["actor.mu.weight"])
        sd[f"mu.{stride * n_hidden}.bias"] = tensor("actor.mu.bias")
    if spec["input"]["kind"] == "grid":
        fe = "features_extractor."
        channels = spec["encoder"]["channels"]
        for i, c_in in enumerate([1] + channels[:-1]):
            sd[fe + f"convs.{i}.weight"] = conv_to_torch(t[f"actor.encoder.conv{i + 1}.weight"], c_in)
            sd[fe + f"convs.{i}.bias"] = torch.from_numpy(t[f"actor.encoder.conv{i + 1}.bias"].copy())
        sd[fe + "dense.weight"] = dense_after_conv_to_torch(t["actor.encoder.dense.weight"], map_sides(spec)[-1], channels[-1])
        sd[fe + "dense.bias"] = torch.from_numpy(t["actor.encoder.dense.bias"].copy())
    return sd


def policy_kwargs(spec: dict) -> dict:
    """SB3 ``policy_kwargs`` for the network a safethrow spec describes."""
    kwargs = dict(net_arch=list(spec["hidden"]), activation_fn=nn.ReLU)
    if spec["input"]["kind"] == "grid":
        e = spec["encoder"]
        kwargs["features_extractor_class"] = PfrCnn
        kwargs["features_extractor_kwargs"] = dict(channels=tuple(e["channels"]), features=e["features"], kernel=e["kernel"])
    return kwargs


def model_for(path, env):
    """A fresh SB3 model of the policy's algorithm and network, built from its spec
    (``MultiInputPolicy`` with ``PfrCnn`` for PFR, ``MlpPolicy`` for EPR), on ``env``, with the
    policy loaded into its actor."""
    from stable_baselines3 import DDPG, SAC, TD3

    spec, _ = read_policy(path)
    algo = {"sac": SAC, "td3": TD3, "ddpg": DDPG}[spec["algo"]]
    policy = "MultiInputPolicy" if spec["input"]["kind"] == "grid" else "MlpPolicy"
    model = algo(policy, env, policy_kwargs=policy_kwargs(spec), learning_starts=0, device="cpu", seed=0)
    if spec.get("layer_norm"):
        with_layer_norms(model.actor, spec)
    load_actor(model, path)
    return model


def with_layer_norms(actor, spec: dict) -> None:
    """SB3's MLPs have no norm layers: rebuilds the actor's hidden layers as Linear → LayerNorm →
    ReLU (``latent_pi`` for SAC, ``mu`` for TD3/DDPG), for acting with a ``layer_norm`` policy (the
    optimizer built beside it does not see the new modules)."""
    name = "latent_pi" if spec["algo"] == "sac" else "mu"
    old = list(getattr(actor, name))
    layers = []
    for m in old:
        layers.append(m)
        if isinstance(m, nn.Linear) and len(layers) < 3 * len(spec["hidden"]):
            layers.append(nn.LayerNorm(m.out_features))
    setattr(actor, name, nn.Sequential(*layers))


def load_actor(model, path) -> None:
    """Loads a safethrow policy into ``model.actor`` of an SB3 SAC, TD3 or DDPG model built with
    the same network (``policy_kwargs(spec)``)."""
    missing, unexpected = model.actor.load_state_dict(actor_state_dict(path), strict=False)
    if missing or unexpected:
        raise ValueError(f"policy {path} does not fit this SB3 actor (missing {missing}, unexpected {unexpected})")
