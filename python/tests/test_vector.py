"""The vector environments against the single one: same seeds, same transitions."""
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import safethrow
from safethrow import SafethrowError
from safethrow.vector import ThrowVectorEnv

from conftest import REPO

RANDOMIZED = dict(config=REPO / "configs" / "object_randomization.json", randomize_object=True)


def assert_same(a, b, path="infos"):
    """Equal structures: dicts key by key, arrays element by element (object arrays by item)."""
    if isinstance(a, dict):
        assert set(a) == set(b), (path, sorted(set(a) ^ set(b)))
        for k in a:
            assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert a.shape == b.shape, path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == np.asarray(b).dtype, (path, a.dtype, np.asarray(b).dtype)
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize("kwargs", [dict(repr="epr", obstacles=3), dict(repr="pfr", obstacles="mixed", grid=10), dict(repr="epr", obstacles=3, **RANDOMIZED)])
def test_vector_env_equals_sync_vector_of_single_envs(kwargs):
    n = 4
    ours = ThrowVectorEnv(n, threads=2, **kwargs)
    ref = SyncVectorEnv([lambda: safethrow.ThrowEnv(**kwargs) for _ in range(n)], autoreset_mode=AutoresetMode.SAME_STEP)
    obs, info = ours.reset(seed=100)
    obs_ref, info_ref = ref.reset(seed=100)
    assert_same(obs, obs_ref, "reset obs")
    assert_same(info, info_ref, "reset info")
    rng = np.random.default_rng(5)
    for step in range(3):
        actions = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        got, want = ours.step(actions), ref.step(actions)
        for name, a, b in zip(("obs", "reward", "terminated", "truncated", "infos"), got, want):
            assert_same(a, b, f"step {step} {name}")
    assert ours.single_observation_space == ref.single_observation_space
    assert ours.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP


def test_vector_env_threads_and_errors():
    env = ThrowVectorEnv(3, obstacles=0, threads=8)
    assert env.threads == 3  # never more threads than environments
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected 3 actions of 4 values"):
        env.step(np.zeros((2, 4), np.float32))
    with pytest.raises(SafethrowError, match="environment 1.*outside"):
        env.step(np.array([[0, 0, 0, 0], [0, 2, 0, 0], [0, 0, 0, 0]], np.float32))
    with pytest.raises(ValueError, match="3 environments need 3 seeds, got 2"):
        env.reset(seed=[1, 2])


def test_sb3_vec_env_equals_single_env():
    pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is not installed: pip install stable-baselines3")
    from safethrow.sb3 import ThrowVecEnv

    n = 3
    venv = ThrowVecEnv(n, obstacles=1, threads=2)
    venv.seed(7)
    obs = venv.reset()
    singles = [safethrow.ThrowEnv(obstacles=1) for _ in range(n)]
    for i, e in enumerate(singles):
        np.testing.assert_array_equal(obs[i], e.reset(seed=7 + i)[0])
    actions = np.random.default_rng(1).uniform(-1, 1, (n, 4)).astype(np.float32)
    next_obs, rewards, dones, infos = venv.step(actions)
    assert dones.all()
    for i, e in enumerate(singles):
        final, r, _, _, info = e.step(actions[i])
        np.testing.assert_array_equal(infos[i]["terminal_observation"], final)
        assert rewards[i] == np.float32(r) and infos[i]["success"] == info["success"]
        np.testing.assert_array_equal(next_obs[i], e.reset()[0])
