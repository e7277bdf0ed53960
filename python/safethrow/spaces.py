"""Observation and action spaces of the throwing task, and the flat Rust row → observation."""
import numbers

import numpy as np
from gymnasium import spaces

def action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, (4,), np.float32)


def observation_space(repr: str, obs_dim: int, grid: int | None) -> spaces.Space:
    """EPR: a Box of 13 + 6K values. PFR: a Dict of the grid (1, M, M) and the values after it
    (`pfr.state`: the paper's 13, or the kernel block and object position, 7)."""
    if repr == "epr":
        return spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    return spaces.Dict(
        {
            "grid": spaces.Box(-np.inf, np.inf, (1, grid, grid), np.float32),
            "proprio": spaces.Box(-np.inf, np.inf, (obs_dim - grid * grid,), np.float32),
        }
    )


def split_rows(rows: np.ndarray, repr: str, grid: int | None):
    """Rows [N, D] as the Rust task lays them out → batched observations (EPR: the rows; PFR:
    a dict of [N, 1, M, M] and [N, extra])."""
    if repr == "epr":
        return rows
    n, m = rows.shape[0], grid
    return {
        "grid": np.ascontiguousarray(rows[:, : m * m].reshape(n, 1, m, m)),
        "proprio": np.ascontiguousarray(rows[:, m * m :]),
    }


def check_repr(repr: str) -> str:
    if repr not in ("epr", "pfr"):
        raise ValueError(f"unknown representation '{repr}' (known: epr, pfr)")
    return repr


def obstacles_arg(obstacles) -> str:
    """The obstacle setting as the Rust side parses it: a count or 'mixed'; anything else (a
    float, a bool, an array, …) is a one-line ValueError naming it."""
    if isinstance(obstacles, str) or (isinstance(obstacles, numbers.Integral) and not isinstance(obstacles, (bool, np.bool_))):
        return str(obstacles)
    shown = " ".join(repr(obstacles).split())
    raise ValueError(f"obstacles must be a count 0..=5 or 'mixed', got {shown[:80]}")


def action_rows(actions, n: int) -> np.ndarray:
    """Actions as a C-contiguous float32 [n, 4] array, with a one-line error for anything else."""
    a = np.asarray(actions, dtype=np.float32)
    if a.size != 4 * n:
        raise ValueError(f"expected {n} actions of 4 values, got an array of shape {a.shape}")
    return np.ascontiguousarray(a.reshape(n, 4))
