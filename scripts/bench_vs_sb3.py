#!/usr/bin/env python3
"""Stable-Baselines3's `train()` timed on the paper's networks, for `scripts/bench_vs_sb3.sh`.

SAC, TD3 and DDPG as SB3 builds them (net_arch [256, 256], the paper's batch sizes), on EPR (31
inputs: 3 obstacles) and PFR (a 15×15 grid + 7 values, `sb3_nets.PfrCnn` as the features
extractor), with a replay buffer of random one-step (terminal) transitions; only `train()` is
timed, after a warm-up. One JSON line per (algorithm, representation) on stdout, with the thread
count torch used.

    python scripts/bench_vs_sb3.py --threads 1 --seconds 10
"""
import argparse
import json
import pathlib
import sys
import time

import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.logger import Logger

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from sb3_nets import PfrCnn, one_step_env  # noqa: E402

ACT = 4
BATCH = {"sac": 256, "td3": 100, "ddpg": 100}
CLASSES = {"sac": SAC, "td3": TD3, "ddpg": DDPG}


def bench(algo, repr_, seconds):
    dim = 31 if repr_ == "epr" else 15 * 15 + 7
    kwargs = dict(net_arch=[256, 256])
    if repr_ == "pfr":
        kwargs.update(features_extractor_class=PfrCnn, features_extractor_kwargs=dict(side=15, extra=7))
    model = CLASSES[algo]("MlpPolicy", one_step_env(ACT, dim), learning_rate=3e-4, buffer_size=4096, batch_size=BATCH[algo], tau=0.005,
                          gamma=0.99, learning_starts=0, policy_kwargs=kwargs, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))
    rng = np.random.default_rng(1)
    for _ in range(4096):
        obs = rng.uniform(-1, 1, (1, dim)).astype(np.float32)
        act = rng.uniform(-1, 1, (1, ACT)).astype(np.float32)
        model.replay_buffer.add(obs, obs, act, np.array([rng.uniform()]), np.array([True]), [{}])
    model.train(gradient_steps=5, batch_size=BATCH[algo])
    updates, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        model.train(gradient_steps=10, batch_size=BATCH[algo])
        updates += 10
    secs = time.perf_counter() - start
    return dict(tool="sb3", sb3_version=stable_baselines3.__version__, torch_version=torch.__version__, algo=algo, repr=repr_,
                grid=15 if repr_ == "pfr" else None, batch_size=BATCH[algo], threads=torch.get_num_threads(),
                updates=updates, seconds=secs, updates_per_s=updates / secs, ms_per_update=1e3 * secs / updates)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--algos", default="sac,td3,ddpg")
    ap.add_argument("--reprs", default="epr,pfr")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    for algo in a.algos.split(","):
        for repr_ in a.reprs.split(","):
            print(json.dumps(bench(algo, repr_, a.seconds)), flush=True)
