"""``ThrowVectorEnv``: N throwing environments stepped together on Rust threads with the GIL
released. Autoreset is same-step (an episode is one step, so next-step autoreset would waste
every other step): ``step`` returns the observations of the next episodes, and the finished ones
in ``infos["final_obs"]`` and ``infos["final_info"]``, laid out as Gymnasium's own vector
environments lay them out, so a sub-environment gives exactly ``ThrowEnv``'s transitions for the
same seeds."""
from __future__ import annotations

import os

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native, spaces
from .seeds import SceneSeeds


def default_threads(num_envs: int) -> int:
    return max(1, min(num_envs, os.cpu_count() or 1))


def seeds_for(seed, n: int) -> list:
    """Gymnasium's convention: an int seeds sub-environment i with seed + i; a list, one each."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int):
        return [seed + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"{n} environments need {n} seeds, got {len(seeds)}")
    return seeds


class Batched:
    """The Rust batch and its per-environment scene-seed streams (shared by the Gymnasium and
    the SB3 vector environments)."""

    def __init__(self, num_envs: int, object: str, obstacles, repr: str, grid: int | None, config, threads: int | None, randomize_object: bool = False):
        self.repr = spaces.check_repr(repr)
        cfg = None if config is None else os.fspath(config)
        self.native = _native.Batch(num_envs, threads or default_threads(num_envs), object, spaces.obstacles_arg(obstacles), repr, grid, cfg, bool(randomize_object))
        self.n = num_envs
        self.grid = self.native.grid
        self.single_observation_space = spaces.observation_space(repr, self.native.obs_dim, self.grid)
        self.single_action_space = spaces.action_space()
        self.streams = [SceneSeeds() for _ in range(num_envs)]
        self.scene_seeds = np.zeros(num_envs, dtype=np.int64)
        self.rows = None

    def reset(self, seeds: list) -> np.ndarray:
        scene = np.array([s.reset(x) for s, x in zip(self.streams, seeds)], dtype=np.uint64)
        self.rows = self.native.reset(scene)
        self.scene_seeds = scene.astype(np.int64)
        return self.rows

    def step(self, actions):
        """Throws, starts the next episodes; returns (finished rows, their scene seeds, outcome arrays)."""
        a = spaces.action_rows(actions, self.n)
        nxt = np.array([s.next() for s in self.streams], dtype=np.uint64)
        finished_rows, finished_seeds = self.rows, self.scene_seeds
        self.rows, out = self.native.step(a, nxt)
        self.scene_seeds = nxt.astype(np.int64)
        return finished_rows, finished_seeds, out

    def obs(self, rows):
        return spaces.split_rows(rows, self.repr, self.grid)

    def single_obs(self, rows, i: int):
        if self.repr == "epr":
            return rows[i].copy()
        o = self.obs(rows[i : i + 1])
        return {k: v[0].copy() for k, v in o.items()}


def final_info(out: dict, seeds: np.ndarray, n: int) -> dict:
    """The finished episodes' outcomes as Gymnasium's vector info: an array per key, each with
    its ``_key`` mask (all set: every episode ends every step)."""
    info = {}

    def put(d, key, value):
        d[key], d[f"_{key}"] = value, np.ones(n, dtype=np.bool_)

    for key in ("success", "landed", "collision", "valid", "landing", "landing_t", "final_pos", "d_g"):
        put(info, key, out[key])
    release = {}
    put(release, "t", out["release_t"])
    put(release, "pos", out["release_pos"])
    put(release, "vel", out["release_vel"])
    put(info, "release", release)
    end = np.full(n, None, dtype=object)
    end[:] = out["end"]
    put(info, "end", end)
    put(info, "mujoco_warnings", out["mujoco_warnings"])
    put(info, "obstacles", out["obstacles"])
    put(info, "scene_seed", seeds)
    return info


class ThrowVectorEnv(VectorEnv):
    """Arguments as ``ThrowEnv``, plus ``num_envs`` and ``threads`` (Rust threads stepping the
    sub-environments; default: min(num_envs, cores))."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int, object: str = "milk", obstacles=3, repr: str = "epr", grid: int | None = None, config=None, threads: int | None = None, randomize_object: bool = False):
        super().__init__()
        self._b = Batched(num_envs, object, obstacles, repr, grid, config, threads, randomize_object)
        self.num_envs = num_envs
        self.repr = self._b.repr
        self.single_observation_space = self._b.single_observation_space
        self.single_action_space = self._b.single_action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    @property
    def threads(self) -> int:
        return self._b.native.threads

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        rows = self._b.reset(seeds_for(seed, self.num_envs))
        return self._b.obs(rows), self._reset_info()

    def step(self, actions):
        finished_rows, finished_seeds, out = self._b.step(actions)
        n = self.num_envs
        final_obs = np.full(n, None, dtype=object)
        for i in range(n):
            final_obs[i] = self._b.single_obs(finished_rows, i)
        infos = {"final_obs": final_obs, "_final_obs": np.ones(n, dtype=np.bool_)}
        infos["final_info"], infos["_final_info"] = final_info(out, finished_seeds, n), np.ones(n, dtype=np.bool_)
        infos.update(self._reset_info())
        terminated = np.ones(n, dtype=np.bool_)
        return self._b.obs(self._b.rows), out["reward"].copy(), terminated, np.zeros(n, dtype=np.bool_), infos

    def _reset_info(self) -> dict:
        n = self.num_envs
        ones = np.ones(n, dtype=np.bool_)
        return {"scene_seed": self._b.scene_seeds.copy(), "_scene_seed": ones, "obstacles": self._obstacle_counts(), "_obstacles": ones.copy()}

    def _obstacle_counts(self) -> np.ndarray:
        return np.asarray(self._b.native.episode_obstacles(), dtype=np.int64)
