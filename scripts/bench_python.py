"""The Python binding side by side, in one run (needs the package installed: scripts/bench_python.sh).

  equivalence  the pure-Python MuJoCo loop (scripts/python_throw_loop.py) against the Rust throw on
               the same seeded scenes and actions: how many outcomes agree
  overhead     throws/s of safethrow.vector.ThrowVectorEnv from Python against `safethrow bench env`
               on exactly the same (scene, action) pairs and thread count: the binding's overhead
  vector       throws/s of safethrow.vector.ThrowVectorEnv with the fast path (the default) and
               with the full simulation (configs/full_simulation.json), the same actions, alternating
  sb3          SB3 SAC (the paper's hyperparameters, 1 update per step) for a fixed number of steps on
               safethrow.sb3.ThrowVecEnv against the same on the pure-Python loop: wall time each

Prints one JSON object per measurement; --out appends them to a JSONL file.
"""
import argparse
import csv
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import safethrow
from safethrow.vector import ThrowVectorEnv

REPO = pathlib.Path(__file__).resolve().parents[1]
CLI = REPO / "target" / "release" / "safethrow"


def machine():
    model = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
    return {"cpu": model, "cores": os.cpu_count(), "python": platform.python_version()}


def emit(row, out):
    row = {**row, "machine": machine(), "time": time.strftime("%Y-%m-%dT%H:%M:%S")}
    print(json.dumps(row), flush=True)
    if out:
        with open(out, "a") as f:
            f.write(json.dumps(row) + "\n")


def pyloop():
    """The pure-Python loop, imported only where used: importing the official bindings loads
    their own module into the process, which the overhead measurement leaves out."""
    sys.path.insert(0, str(REPO / "scripts"))
    import python_throw_loop

    return python_throw_loop


def equivalence(n, obstacles, out, compare=None):
    env = safethrow.ThrowEnv("milk", obstacles)
    # Another build of the same throws (a config), timed in the same loop.
    other = safethrow.ThrowEnv("milk", obstacles, config=compare) if compare else None
    loop = pyloop().PyThrow(env._native.throw_setup())
    rng = np.random.default_rng(2026)
    agree, reward_diff, pos_diff, mismatches = 0, 0.0, 0.0, []
    rust_s = py_s = other_s = 0.0
    for i in range(n):
        seed = 70_000 + i
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        t0 = time.perf_counter()
        env.reset(seed=seed)
        _, r, _, _, info = env.step(action)
        t1 = time.perf_counter()
        py = loop.throw(env.scene(), action)
        py_s += time.perf_counter() - t1
        rust_s += t1 - t0
        if other:
            t2 = time.perf_counter()
            other.reset(seed=seed)
            _, r_other, _, _, _ = other.step(action)
            other_s += time.perf_counter() - t2
            if r_other != r:
                mismatches.append({"seed": seed, "compare_config_reward": r_other, "reward": r})
        same = all(py[k] == info[k] for k in ("success", "landed", "collision", "valid", "end"))
        agree += same
        reward_diff = max(reward_diff, abs(py["reward"] - r))
        pos_diff = max(pos_diff, float(np.max(np.abs(py["final_pos"] - info["final_pos"]))))
        if not same:
            mismatches.append({"seed": seed, "action": action.tolist(), "rust": {k: info[k] for k in ("success", "collision", "end")}, "python": {k: py[k] for k in ("success", "collision", "end")}})
    row = {"bench": "equivalence", "obstacles": obstacles, "throws": n, "outcomes_agree": agree, "max_reward_diff": reward_diff, "max_final_pos_diff_m": pos_diff, "rust_env_throws_per_s": n / rust_s, "python_loop_throws_per_s": n / py_s, "mismatches": mismatches}
    if other:
        row |= {"compare_config": str(compare), "compare_throws_per_s": n / other_s}
    emit(row, out)


def overhead(throws, num_envs, threads, obstacles, out):
    venv = ThrowVectorEnv(num_envs, obstacles=obstacles, threads=threads)
    steps = throws // num_envs
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1, 1, (steps, num_envs, 4)).astype(np.float32)
    venv.reset(seed=123)
    venv.step(actions[0])  # warm: every model loaded before the clock starts
    done = []

    def timed_python():
        done.clear()
        venv.reset(seed=123)
        t0 = time.perf_counter()
        for k in range(steps):
            _, _, _, _, info = venv.step(actions[k])
            done.append(info["final_info"]["scene_seed"])
        return time.perf_counter() - t0

    timed_python()  # the throws it makes are the workload (the same every time)
    seeds = np.concatenate(done)
    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
        w = csv.writer(f)
        w.writerow(["scene_seed", "a0", "a1", "a2", "a3"])
        for s, a in zip(seeds, actions.reshape(-1, 4)):
            w.writerow([int(s)] + [repr(float(x)) for x in a])
        workload = f.name
    # The Rust benchmark before and after, so that drift of the machine shows.
    rust_before = rust_bench(workload, threads, obstacles)
    py_s = timed_python()
    rust_after = rust_bench(workload, threads, obstacles)
    os.unlink(workload)
    rust_rate = 0.5 * (rust_before + rust_after)
    py_rate = len(seeds) / py_s
    emit(
        {
            "bench": "overhead",
            "obstacles": obstacles,
            "throws": int(len(seeds)),
            "num_envs": num_envs,
            "threads": threads,
            "python_vector_env_throws_per_s": py_rate,
            "rust_bench_env_throws_per_s": rust_rate,
            "rust_before_after": [rust_before, rust_after],
            "overhead": 1.0 - py_rate / rust_rate,
        },
        out,
    )


def vector(throws, num_envs, threads, obstacles, rounds, out):
    full_cfg = REPO / "configs" / "full_simulation.json"
    envs = {"fast_path": ThrowVectorEnv(num_envs, obstacles=obstacles, threads=threads), "full": ThrowVectorEnv(num_envs, obstacles=obstacles, threads=threads, config=full_cfg)}
    steps = throws // num_envs
    actions = np.random.default_rng(7).uniform(-1, 1, (steps, num_envs, 4)).astype(np.float32)
    rates = {k: [] for k in envs}
    for venv in envs.values():
        venv.reset(seed=123)
        venv.step(actions[0])  # warm: every model loaded before the clock starts
    for _ in range(rounds):
        for name, venv in envs.items():
            venv.reset(seed=123)
            t0 = time.perf_counter()
            for k in range(steps):
                venv.step(actions[k])
            rates[name].append(steps * num_envs / (time.perf_counter() - t0))
    best = {k: max(v) for k, v in rates.items()}
    emit({"bench": "vector", "num_envs": num_envs, "threads": threads, "obstacles": obstacles, "throws": steps * num_envs, "rounds": rounds, "throws_per_s": rates, "fast_over_full_best": best["fast_path"] / best["full"]}, out)


def rust_bench(workload, threads, obstacles):
    cmd = [str(CLI), "bench", "env", "--workers", str(threads), "--obstacles", str(obstacles), "--workload", workload, "--json"]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)["throws_per_s"]


def sb3(steps, obstacles, threads, out):
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    from safethrow.sb3 import ThrowVecEnv

    torch.set_num_threads(threads)
    setup = safethrow.ThrowEnv("milk", obstacles)._native.throw_setup()
    envs = {
        "safethrow.sb3.ThrowVecEnv": lambda: ThrowVecEnv(1, obstacles=obstacles, threads=1),
        "pure-Python MuJoCo loop": lambda: DummyVecEnv([lambda: pyloop().PyThrowEnv(setup, obstacles)]),
    }
    for name, make in envs.items():
        venv = make()
        # configs/sac_epr.json: the paper's SAC; one gradient step per environment step.
        model = SAC("MlpPolicy", venv, learning_rate=3e-4, buffer_size=50_000, learning_starts=100, batch_size=256, tau=0.005, gamma=0.99, train_freq=1, gradient_steps=1, policy_kwargs=dict(net_arch=[256, 256]), seed=0, device="cpu")
        model.set_logger(Logger(folder=None, output_formats=[]))
        t0 = time.perf_counter()
        model.learn(total_timesteps=steps)
        wall = time.perf_counter() - t0
        emit({"bench": "sb3_sac", "env": name, "obstacles": obstacles, "steps": steps, "updates": steps - 100, "torch_threads": threads, "wall_s": wall, "steps_per_s": steps / wall}, out)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", nargs="+", choices=["equivalence", "overhead", "vector", "sb3"])
    p.add_argument("--obstacles", type=int, default=3)
    p.add_argument("--throws", type=int, default=2000, help="overhead: throws per measurement")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--equivalence-throws", type=int, default=100)
    p.add_argument("--sb3-steps", type=int, default=2000)
    p.add_argument("--compare-config", help="equivalence: also time the Rust env with this config on the same throws (e.g. configs/no_contact_gate.json)")
    p.add_argument("--out", help="append the JSON rows to this file")
    a = p.parse_args()
    if "equivalence" in a.what:
        equivalence(a.equivalence_throws, a.obstacles, a.out, a.compare_config)
    if "overhead" in a.what:
        for threads in sorted({1, a.threads}):
            overhead(a.throws, a.num_envs, threads, a.obstacles, a.out)
    if "vector" in a.what:
        for threads in sorted({1, a.threads}):
            vector(a.throws, a.num_envs, threads, a.obstacles, 3, a.out)
    if "sb3" in a.what:
        sb3(a.sb3_steps, a.obstacles, 1, a.out)


if __name__ == "__main__":
    main()
