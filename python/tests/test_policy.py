"""Trained policies from Python: the numpy actor takes the Rust evaluation's action per scene."""
import csv
import json

import numpy as np
import pytest

import safethrow
from safethrow import policy as policy_mod
from conftest import REPO

RUNS = REPO / "results" / "runs"


def eval_throws(cli, run, obstacles, tmp_path, episodes=20, policy="best"):
    out = tmp_path / "throws.csv"
    cli("eval", "--run", str(run), "--objects", "milk", "--obstacles", str(obstacles), "--episodes", str(episodes), "--csv", str(tmp_path / "grid.csv"), "--episodes-csv", str(out), "--policy", policy)
    with open(out) as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("run, repr, obstacles", [("sac_epr_milk_k3", "epr", 3), ("td3_epr_milk_k0", "epr", 0), ("sac_pfr15_milk_mixed", "pfr", 5)])
def test_numpy_actor_and_env_reproduce_safethrow_eval(cli, tmp_path, run, repr, obstacles):
    actor = safethrow.policy.load(RUNS / run / "policy.safetensors")
    # The run's own resolved config: `eval --run` uses it, and the task's defaults may have moved on.
    env = safethrow.ThrowEnv("milk", obstacles, repr, config=RUNS / run / "config.json")
    rows = eval_throws(cli, RUNS / run, obstacles, tmp_path)
    assert len(rows) == 20
    for row in rows:
        obs, _ = env.reset(seed=int(row["scene_seed"]))
        rust_action = np.array([float(row[f"a{k}"]) for k in range(4)], np.float32)
        np.testing.assert_allclose(actor(obs), rust_action, atol=1e-5, rtol=0)
        # The Rust action itself, thrown from Python, has the Rust outcome exactly.
        _, reward, _, _, info = env.step(rust_action)
        assert reward == float(row["reward"])
        assert info["success"] == (row["success"] == "true") and info["collision"] == (row["collision"] == "true")


def test_batched_actions_match_single():
    actor = safethrow.policy.load(RUNS / "sac_pfr15_milk_mixed" / "policy.safetensors")
    env = safethrow.ThrowEnv("milk", 3, "pfr", config=RUNS / "sac_pfr15_milk_mixed" / "config.json")
    obs = [env.reset(seed=s)[0] for s in range(4)]
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    np.testing.assert_allclose(actor(batch), np.stack([actor(o) for o in obs]), atol=1e-6)


def test_bad_policy_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        policy_mod.load(tmp_path / "missing.safetensors")
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x05\x00")
    with pytest.raises(ValueError, match="too short"):
        policy_mod.load(bad)
    actor = policy_mod.load(RUNS / "sac_epr_milk_k3" / "policy.safetensors")
    with pytest.raises(ValueError, match="reads 31 values"):
        actor(np.zeros(13, np.float32))


@pytest.mark.parametrize("run, repr, obstacles", [("sac_epr_milk_k3", "epr", 3), ("td3_epr_milk_k0", "epr", 0), ("sac_pfr15_milk_mixed", "pfr", 1)])
def test_policy_in_an_sb3_actor_acts_as_the_numpy_actor(run, repr, obstacles):
    pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is not installed: pip install stable-baselines3")
    from safethrow.sb3 import model_for

    path = RUNS / run / "policy.safetensors"
    env = safethrow.ThrowEnv("milk", obstacles, repr, config=RUNS / run / "config.json")
    model = model_for(path, env)
    actor = policy_mod.load(path)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], actor(obs), atol=1e-5)


def test_sb3_sac_trains_on_the_pfr_vec_env_with_pfrcnn():
    pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is not installed: pip install stable-baselines3")
    from stable_baselines3 import SAC

    from safethrow.sb3 import PfrCnn, ThrowVecEnv

    venv = ThrowVecEnv(2, obstacles="mixed", repr="pfr", grid=10, threads=2)
    model = SAC("MultiInputPolicy", venv, policy_kwargs=dict(features_extractor_class=PfrCnn, net_arch=[64, 64]), learning_starts=8, batch_size=8, device="cpu", seed=0)
    model.learn(total_timesteps=24)
    assert model.num_timesteps == 24 and model.replay_buffer.size() == 12
    assert isinstance(model.actor.features_extractor, PfrCnn)


@pytest.mark.parametrize("algo, layer_norm", [("td3", False), ("sac", True)])
def test_a_network_the_spec_changes_trains_saves_and_acts_alike_in_python(cli, tmp_path, algo, layer_norm):
    """The network is what the policy file's spec says: a third convolution, other widths and
    layer norms are a config change, and numpy (and SB3, when installed) build them from the file
    and take the actions `safethrow eval` takes."""
    cfg = tmp_path / "changed_network.json"
    learner = {"algo": algo, "hidden": [32, 24], "learning_starts": 24, "batch_size": 16, "encoder": {"channels": [4, 6, 8], "features": 20}, "layer_norm": layer_norm}
    cfg.write_text(json.dumps({"learner": learner, "train": {"repr": "pfr", "obstacles": "mixed"}, "pfr": {"grid": 9}}))
    run = tmp_path / "run"
    cli("train", "--config", str(cfg), "--steps", "64", "--workers", "1", "--learner-threads", "1", "--eval-every", "0", "--eval-episodes", "20", "--out", str(run))
    path = run / "policy.safetensors"
    spec, tensors = policy_mod.read_policy(path)
    assert spec["encoder"] == {"channels": [4, 6, 8], "kernel": 3, "features": 20} and spec["hidden"] == [32, 24] and spec["layer_norm"] == layer_norm
    assert tensors["actor.encoder.conv3.weight"].shape == (9 * 6, 8) and tensors["actor.encoder.dense.weight"].shape == (3 * 3 * 8, 20)
    if layer_norm:
        # Trained: the norms' scales have moved off their initial ones.
        assert tensors["actor.latent_pi.1.norm.weight"].shape == (24,) and not np.allclose(tensors["actor.latent_pi.1.norm.weight"], 1.0)
    actor = policy_mod.load(path)
    env = safethrow.ThrowEnv("milk", 3, "pfr", config=run / "config.json")
    rows = eval_throws(cli, run, 3, tmp_path, episodes=8, policy="final")
    obs = [env.reset(seed=int(row["scene_seed"]))[0] for row in rows]
    rust = np.array([[float(row[f"a{k}"]) for k in range(4)] for row in rows], np.float32)
    ours = np.stack([actor(o) for o in obs])
    np.testing.assert_allclose(ours, rust, atol=1e-5, rtol=0)
    assert np.ptp(rust, axis=0).max() > 1e-3, "the actions must differ between scenes for the check to mean anything"
    try:
        from safethrow.sb3 import model_for
    except ImportError:
        return
    model = model_for(path, env)
    np.testing.assert_allclose(np.stack([model.predict(o, deterministic=True)[0] for o in obs]), rust, atol=1e-5, rtol=0)
