"""Fuzzing the Python entry points' arguments: random values of random types for every argument
of the environment, the vector environment, reset, step and policy loading. Each call must return
or raise an ordinary Python exception with a one-line message, never crash the interpreter or
hang. Runs SAFETHROW_FUZZ_SECONDS (default 5) here; ``bash scripts/fuzz_python.sh MINUTES`` runs
it long. A crash kills the pytest process, which fails the suite; the argument list being tried
is printed before each call when SAFETHROW_FUZZ_VERBOSE=1, so the last line names it.
"""
import math
import os
import random
import time

import gymnasium
import numpy as np

import safethrow
from safethrow import policy as sp
from safethrow.vector import ThrowVectorEnv

from conftest import REPO

SECONDS = float(os.environ.get("SAFETHROW_FUZZ_SECONDS", "5"))
VERBOSE = os.environ.get("SAFETHROW_FUZZ_VERBOSE") == "1"

EXPECTED = (ValueError, TypeError, KeyError, IndexError, OverflowError, RuntimeError, OSError, safethrow.SafethrowError, safethrow.MujocoError, NotImplementedError, AssertionError, gymnasium.error.Error)


def value(rng: random.Random):
    """A random argument: plausible values, extremes and wrong types."""
    kind = rng.randrange(16)
    if kind == 0:
        return rng.choice(["milk", "banana", "coke_can", "sneaker", "mixed", "epr", "pfr", "", "MILK", "milk\n", "\x00", "../", "é", "3", "-1"])
    if kind == 1:
        return rng.choice([0, 1, 2, 3, 5, 8, 9, -1, 2**31, 2**63, -(2**63), 10**30])
    if kind == 2:
        return rng.choice([0.0, -0.0, 0.5, 1.0, -1.0, 1e308, -1e308, 1e-320, math.nan, math.inf, -math.inf])
    if kind == 3:
        return None
    if kind == 4:
        return rng.choice([True, False])
    if kind == 5:
        return [value(rng) for _ in range(rng.randrange(6))]
    if kind == 6:
        return {str(value(rng)): value(rng) for _ in range(rng.randrange(3))}
    if kind == 7:
        shape = [rng.randrange(0, 5) for _ in range(rng.randrange(1, 3))]
        dtype = rng.choice([np.float32, np.float64, np.int64, np.bool_, np.uint8])
        return (np.random.default_rng(rng.randrange(2**32)).standard_normal(shape) * rng.choice([1, 1e6, 1e-6])).astype(dtype)
    if kind == 8:
        return np.array([rng.choice([math.nan, math.inf, 2.0, -2.0, 0.3])] * 4, dtype=np.float32)
    if kind == 9:
        return rng.choice([str(REPO / "configs" / "sac_pfr.json"), str(REPO / "configs" / "default.json"), str(REPO / "README.md"), "/nonexistent.json", str(REPO), str(REPO / "results" / "sweeps" / "table1" / "sac-epr-k3-milk-s0" / "policy.safetensors")])
    if kind == 10:
        return rng.randrange(-3, 40)
    if kind == 11:
        return object()
    if kind == 12:
        return b"\xff\xfe"
    if kind == 13:
        return np.float32(rng.choice([0.1, math.nan]))
    if kind == 14:
        return (1, 2)
    return rng.uniform(-2, 2)


def one_line(e: BaseException) -> bool:
    text = str(e)
    return "\n" not in text.strip()


def call(f, *args, **kwargs):
    if VERBOSE:
        print(f"{getattr(f, '__name__', f)} {args!r} {kwargs!r}", flush=True)
    try:
        return f(*args, **kwargs)
    except EXPECTED as e:
        # Our own errors must be one line; Python's and numpy's own messages may be longer.
        if isinstance(e, (safethrow.SafethrowError, safethrow.MujocoError)):
            assert one_line(e), f"{f}: a multi-line error: {e!r}"
        return None


ENV_KEYS = ["object", "obstacles", "repr", "grid", "config", "randomize_object"]


def random_kwargs(rng, keys):
    kw = {}
    for k in keys:
        if rng.random() < 0.5:
            kw[k] = value(rng)
    return kw


def test_entry_points_take_any_argument_without_crashing():
    rng = random.Random(int(os.environ.get("SAFETHROW_FUZZ_SEED", "1")))
    good = safethrow.ThrowEnv(object="milk", obstacles=1, repr="pfr", grid=6)
    good.reset(seed=1)
    vec_good = ThrowVectorEnv(2, object="milk", obstacles=1, repr="epr", grid=None, config=None, threads=1)
    vec_good.reset(seed=3)
    tried = 0
    started = time.monotonic()
    while time.monotonic() - started < SECONDS:
        choice = rng.randrange(7)
        t0 = time.monotonic()
        if choice == 0:
            env = call(safethrow.ThrowEnv, **random_kwargs(rng, ENV_KEYS))
            if env is not None:
                call(env.reset, seed=value(rng) if rng.random() < 0.7 else rng.randrange(10**6))
                call(env.step, value(rng))
        elif choice == 1:
            call(good.reset, seed=value(rng), options=value(rng) if rng.random() < 0.3 else None)
        elif choice == 2:
            call(good.step, value(rng))
        elif choice == 3:
            v = call(ThrowVectorEnv, rng.choice([1, 2, 0, -1, value(rng)]), **random_kwargs(rng, ENV_KEYS + ["threads"]))
            if v is not None:
                call(v.reset, seed=value(rng))
                call(v.step, value(rng))
                v.close()
        elif choice == 4:
            call(vec_good.step, value(rng))
        elif choice == 5:
            call(vec_good.reset, seed=value(rng))
        else:
            call(sp.load, value(rng))
        took = time.monotonic() - t0
        assert took < 10, f"one call took {took:.1f} s"
        tried += 1
    print(f"python arguments: {tried} calls in {time.monotonic() - started:.1f} s, no crash")
    assert tried > 0
