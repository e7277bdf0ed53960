"""The Gymnasium environment: API checks, agreement with `safethrow episode`, errors."""
import json
import warnings

import gymnasium as gym
import numpy as np
import pytest

import safethrow
from safethrow import MujocoError, MujocoWarning, SafethrowError, _native

from conftest import REPO

# Gymnasium's checker warns about unbounded Box spaces; ours are unbounded on purpose (no honest
# finite bound holds for every config), so those two messages are expected.
UNBOUNDED = ("minimum value is -infinity", "maximum value is infinity")
# SB3's checker takes the (1, M, M) grid for an image meant for its CnnPolicy (uint8, 0-255, at
# least 36x36); it is a float potential field read by safethrow.sb3.PfrCnn instead.
NOT_AN_IMAGE = ("observation grid is an image", "observation space grid is an image", "minimal resolution for an image")


def check_quietly(check, env, expected=UNBOUNDED):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check(env)
    other = [str(w.message) for w in caught if not any(u in str(w.message) for u in expected)]
    assert other == [], other


@pytest.mark.parametrize("kwargs", [dict(repr="epr", obstacles=3), dict(repr="pfr", obstacles="mixed", grid=10)])
def test_gymnasium_check_env(kwargs):
    from gymnasium.utils.env_checker import check_env

    check_quietly(check_env, gym.make("safethrow/Throw-v0", **kwargs).unwrapped)


@pytest.mark.parametrize("kwargs", [dict(repr="epr", obstacles=3), dict(repr="pfr", obstacles="mixed", grid=10)])
def test_sb3_check_env(kwargs):
    sb3 = pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is not installed: pip install stable-baselines3")
    from stable_baselines3.common.env_checker import check_env

    check_quietly(lambda e: check_env(e, warn=True), gym.make("safethrow/Throw-v0", **kwargs).unwrapped, UNBOUNDED + NOT_AN_IMAGE)
    assert sb3.__version__


def test_spaces_and_one_step():
    env = gym.make("safethrow/Throw-v0", object="milk", obstacles=2)
    assert env.observation_space.shape == (13 + 6 * 2,)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (25,)
    assert info == {"scene_seed": 3, "obstacles": 2}
    _, reward, terminated, truncated, info = env.step(np.zeros(4, np.float32))
    assert terminated and not truncated
    assert set(info) >= {"success", "landed", "collision", "valid", "landing", "release", "end"}
    assert info["success"] == (info["landed"] and not info["collision"])
    with pytest.raises(SafethrowError, match="call reset"):
        env.step(np.zeros(4, np.float32))
    pfr = gym.make("safethrow/Throw-v0", repr="pfr", grid=20, obstacles=5)
    obs, _ = pfr.reset(seed=1)
    assert obs["grid"].shape == (1, 20, 20) and obs["proprio"].shape == (13,)
    assert pfr.observation_space.contains(obs)


def test_unseeded_resets_follow_the_first_seed():
    a, b = safethrow.ThrowEnv(obstacles=1), safethrow.ThrowEnv(obstacles=1)
    seeds_a = [a.reset(seed=42)[1]["scene_seed"]] + [a.reset()[1]["scene_seed"] for _ in range(3)]
    seeds_b = [b.reset(seed=42)[1]["scene_seed"]] + [b.reset()[1]["scene_seed"] for _ in range(3)]
    assert seeds_a == seeds_b and seeds_a[0] == 42 and len(set(seeds_a)) == 4


def pairs(n=50):
    """50 seeded (scene, action) pairs over objects, counts and both representations."""
    rng = np.random.default_rng(2026)
    for i in range(n):
        yield dict(
            seed=int(rng.integers(0, 2**40)),
            object=safethrow.OBJECTS[i % 4],
            obstacles=int(rng.integers(0, 6)),
            repr="pfr" if i % 5 == 0 else "epr",
            action=rng.uniform(-1, 1, 4).astype(np.float32),
        )


def test_python_and_cli_agree_exactly(cli):
    envs = {}
    for p in pairs():
        key = (p["object"], p["obstacles"], p["repr"])
        env = envs.setdefault(key, safethrow.ThrowEnv(p["object"], p["obstacles"], p["repr"]))
        obs, _ = env.reset(seed=p["seed"])
        _, reward, _, _, info = env.step(p["action"])
        # Through float32, as the environment reads its action; repr() round-trips exactly.
        action = ",".join(repr(float(x)) for x in p["action"])
        out = json.loads(cli("episode", "--seed", str(p["seed"]), "--object", p["object"], "--obstacles", str(p["obstacles"]), "--action", action, "--json"))
        where = f"{p}"
        if p["repr"] == "epr":
            np.testing.assert_array_equal(obs, np.float32(out["obs_epr"]), err_msg=where)
        else:
            np.testing.assert_array_equal(obs["grid"][0], np.float32(out["pfr"]), err_msg=where)
            np.testing.assert_array_equal(obs["proprio"], np.float32(out["obs_epr"][:13]), err_msg=where)
        assert reward == out["reward"], where
        for k in ("success", "landed", "collision", "valid", "end", "d_g", "landing_t"):
            assert info[k] == out[k], (k, where)
        np.testing.assert_array_equal(info["landing"], out["landing"], err_msg=where)
        np.testing.assert_array_equal(info["final_pos"], out["final_pos"], err_msg=where)
        np.testing.assert_array_equal(info["release"]["vel"], out["release"]["vel"], err_msg=where)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(object="apple"), "unknown object 'apple'"),
        (dict(obstacles=9), "obstacles must be a count"),
        (dict(obstacles=2.5), "obstacles must be a count"),
        (dict(repr="image"), "unknown representation 'image'"),
        (dict(repr="pfr", grid=3), "grid 3 is too small"),
        (dict(config="/nonexistent/config.json"), "cannot read config /nonexistent/config.json"),
    ],
)
def test_bad_settings_raise_with_the_cli_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        safethrow.ThrowEnv(**kwargs)


def test_bad_config_key_is_named(tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text('{"sim": {"timestepp": 0.002}}')
    with pytest.raises(SafethrowError, match="timestepp"):
        safethrow.ThrowEnv(config=cfg)


@pytest.mark.parametrize(
    "action, error, message",
    [
        ([1.5, 0, 0, 0], SafethrowError, r"action component 1 is 1.5, outside \[-1, 1\]"),
        ([0, 0, np.nan, 0], SafethrowError, "action component 3 is NaN"),
        ([0, 0, 0], ValueError, "expected 1 actions of 4 values"),
    ],
)
def test_bad_actions_raise(action, error, message):
    env = safethrow.ThrowEnv(obstacles=0)
    env.reset(seed=0)
    with pytest.raises(error, match=message):
        env.step(np.asarray(action, dtype=np.float32))


def test_mujoco_error_is_an_exception_not_the_end(small_arena_config):
    env = safethrow.ThrowEnv(obstacles=3, config=small_arena_config)
    env.reset(seed=1)
    with pytest.raises(MujocoError, match="mj_stackAlloc: out of memory"):
        env.step(np.zeros(4, np.float32))
    # The interpreter and other environments go on.
    ok = safethrow.ThrowEnv(obstacles=0)
    ok.reset(seed=1)
    assert ok.step(np.zeros(4, np.float32))[4]["valid"]


def test_mujoco_error_and_warning_from_inside_mujoco():
    with pytest.raises(MujocoError, match="deliberate"):
        _native._raise_mujoco_error("deliberate")
    with pytest.warns(MujocoWarning, match="a warning"):
        _native._raise_mujoco_warning("a warning")


def test_object_randomization_changes_the_object_per_scene_seed():
    cfg = REPO / "configs" / "object_randomization.json"
    plain = safethrow.ThrowEnv(obstacles=0)
    drawn = safethrow.ThrowEnv(obstacles=0, config=cfg, randomize_object=True)
    again = safethrow.ThrowEnv(obstacles=0, config=cfg, randomize_object=True)
    off = safethrow.ThrowEnv(obstacles=0, config=cfg)  # ranges given, flag off: the nominal object
    action = np.zeros(4, np.float32)
    moved = 0
    for seed in range(4):
        infos = []
        for env in (plain, drawn, again, off):
            env.reset(seed=seed)
            infos.append(env.step(action)[4])
        p, d, a, o = infos
        np.testing.assert_array_equal(d["final_pos"], a["final_pos"])  # the draw follows the seed
        np.testing.assert_array_equal(p["final_pos"], o["final_pos"])
        moved += not np.array_equal(p["landing"], d["landing"])
    assert moved == 4, moved
    with pytest.raises(SafethrowError, match="randomize_object needs object_randomization ranges in the config"):
        safethrow.ThrowEnv(randomize_object=True)
