"""A safethrow policy in Stable-Baselines3: loads RUN/policy.safetensors into an SB3 actor
(safethrow.sb3.load_actor states the weight-layout conversion), throws it on the Python
environment at the held-out scenes `safethrow eval` uses, and compares per scene: the action
(SB3's deterministic predict against the Rust actor's, to 1e-5) and the outcome (success and
collision of SB3's action thrown from Python against the Rust evaluation's; the reward too). Needs SB3 + torch and the package installed.

  python scripts/policy_in_sb3.py --run results/runs/sac_epr_milk_k3 --obstacles 3 --episodes 100
"""
import argparse
import csv
import json
import pathlib
import subprocess
import tempfile
import time

import numpy as np
import torch

import safethrow
from safethrow.policy import read_policy
from safethrow.sb3 import model_for

REPO = pathlib.Path(__file__).resolve().parents[1]
CLI = REPO / "target" / "release" / "safethrow"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, type=pathlib.Path)
    p.add_argument("--object", default="milk")
    p.add_argument("--obstacles", type=int, required=True)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--out", help="append the JSON result to this file")
    a = p.parse_args()
    torch.set_num_threads(1)
    spec, _ = read_policy(a.run / "policy.safetensors")
    repr_ = "pfr" if spec["input"]["kind"] == "grid" else "epr"
    grid = spec["input"].get("side")
    env = safethrow.ThrowEnv(a.object, a.obstacles, repr_, grid)
    model = model_for(a.run / "policy.safetensors", env)

    with tempfile.TemporaryDirectory() as tmp:
        throws = pathlib.Path(tmp) / "throws.csv"
        subprocess.run([str(CLI), "eval", "--run", str(a.run), "--objects", a.object, "--obstacles", str(a.obstacles), "--episodes", str(a.episodes), "--csv", str(pathlib.Path(tmp) / "grid.csv"), "--episodes-csv", str(throws)], check=True, capture_output=True)
        rows = list(csv.DictReader(open(throws)))

    worst, same_outcome, same_reward, reward_diff, successes_rust, successes_sb3, mismatches = 0.0, 0, 0, 0.0, 0, 0, []
    for row in rows:
        obs, _ = env.reset(seed=int(row["scene_seed"]))
        action, _ = model.predict(obs, deterministic=True)
        rust = np.array([float(row[f"a{k}"]) for k in range(4)], np.float32)
        worst = max(worst, float(np.max(np.abs(action - rust))))
        _, reward, _, _, info = env.step(action)
        rust_success, rust_collision = row["success"] == "true", row["collision"] == "true"
        same = info["success"] == rust_success and info["collision"] == rust_collision
        same_outcome += same
        # A failed throw's reward follows where the object stops, which an action ~1e-7 away
        # moves a little: counted apart from the verdicts.
        same_reward += reward == float(row["reward"])
        reward_diff = max(reward_diff, abs(reward - float(row["reward"])))
        successes_rust += rust_success
        successes_sb3 += info["success"]
        if not same:
            mismatches.append({"scene_seed": int(row["scene_seed"]), "rust": [rust_success, rust_collision], "sb3": [info["success"], info["collision"]]})
    result = {
        "run": str(a.run.relative_to(REPO) if a.run.is_absolute() else a.run),
        "algo": spec["algo"],
        "repr": repr_,
        "object": a.object,
        "obstacles": a.obstacles,
        "scenes": len(rows),
        "max_action_diff": worst,
        "actions_within_1e-5": worst <= 1e-5,
        "same_outcome": same_outcome,
        "same_reward_bit_for_bit": same_reward,
        "max_reward_diff": reward_diff,
        "success_rust_eval": successes_rust / len(rows),
        "success_sb3_actor": successes_sb3 / len(rows),
        "mismatches": mismatches,
        "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    print(json.dumps(result), flush=True)
    if a.out:
        with open(a.out, "a") as f:
            f.write(json.dumps(result) + "\n")
    if worst > 1e-5:
        raise SystemExit(f"actions differ by {worst:.2e} > 1e-5")


if __name__ == "__main__":
    main()
