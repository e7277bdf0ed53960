"""Does Stable-Baselines3's own TD3 (or DDPG, SAC) saturate its actor on the PFR task as ours does?

SB3 trains on safethrow's vector env (one environment, mixed 0-5 obstacles, milk, PFR grid 15,
`PfrCnn`) with the paper's hyperparameters and the same exploration noise as our TD3 and DDPG
(Gaussian, sd 0.1). Every `--every` steps its deterministic actor acts on `--scenes` validation
scenes (from 900,000,000): the share of action components at the box edge (|a| > 0.999), the
mean |pre-tanh| output, and the success of those throws. One JSON line per check to stdout.

    target/sb3env/bin/python scripts/sb3_saturation_check.py --algo td3 --steps 6000 > out.jsonl
"""
import argparse
import json
import time

import numpy as np
import torch
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise

import safethrow
from safethrow.sb3 import PfrCnn, ThrowVecEnv

VALIDATION_SEED = 900_000_000


def check(model, scenes: int) -> dict:
    env = safethrow.ThrowEnv(obstacles="mixed", repr="pfr")
    at_edge, pre, success = [], [], []
    for i in range(scenes):
        obs, _ = env.reset(seed=VALIDATION_SEED + i)
        batch = {k: torch.as_tensor(v[None]) for k, v in obs.items()}
        with torch.no_grad():
            actor = model.actor
            if isinstance(model, SAC):
                mean, _, _ = actor.get_action_dist_params(batch)
                raw = mean
            else:
                features = actor.extract_features(batch, actor.features_extractor)
                raw = actor.mu[:-1](features)  # the layers before the final tanh
        a = np.tanh(raw.numpy()[0]).astype(np.float32)
        at_edge.append(np.mean(np.abs(a) > 0.999))
        pre.append(np.mean(np.abs(raw.numpy()[0])))
        _, _, _, _, info = env.step(a)
        success.append(info["success"])
    return {"at_edge": float(np.mean(at_edge)), "mean_abs_pre_tanh": float(np.mean(pre)), "success": float(np.mean(success))}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--algo", choices=["td3", "ddpg", "sac"], default="td3")
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--every", type=int, default=1000)
    p.add_argument("--scenes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    env = ThrowVecEnv(1, obstacles="mixed", repr="pfr")
    env.seed(args.seed * 1_000_003)
    common = dict(learning_rate=3e-4, buffer_size=50_000, learning_starts=100, tau=0.005, gamma=0.99,
                  train_freq=1, gradient_steps=1, device="cpu", seed=args.seed,
                  policy_kwargs=dict(features_extractor_class=PfrCnn, net_arch=[256, 256]))
    if args.algo == "sac":
        model = SAC("MultiInputPolicy", env, batch_size=256, **common)
    else:
        noise = NormalActionNoise(np.zeros(4), 0.1 * np.ones(4))
        algo = TD3 if args.algo == "td3" else DDPG
        model = algo("MultiInputPolicy", env, batch_size=100, action_noise=noise, **common)
    start = time.time()
    print(json.dumps({"step": 0, "algo": args.algo, "seed": args.seed, **check(model, args.scenes)}), flush=True)
    done = 0
    while done < args.steps:
        model.learn(total_timesteps=args.every, reset_num_timesteps=False)
        done += args.every
        print(json.dumps({"step": done, "algo": args.algo, "seed": args.seed, "wall_s": round(time.time() - start, 1), **check(model, args.scenes)}), flush=True)


if __name__ == "__main__":
    main()
