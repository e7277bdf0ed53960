#!/usr/bin/env bash
# The Python binding's evidence, in one run on a quiet machine: the pure-Python MuJoCo loop checked
# against the Rust throw (100 seeded throws), the vector env's throughput from Python against
# `safethrow bench env` on the same throws (1 and 2 threads, 16 and 64 environments), SB3 SAC on
# safethrow.sb3.ThrowVecEnv against the same on the pure-Python loop, and the committed policies
# loaded into SB3 actors against `safethrow eval` on 500 held-out scenes. Uses the SB3 virtual
# environment of scripts/bench_vs_sb3.sh (target/sb3env, made on first use) plus mujoco==3.17.0.
#
#   bash scripts/bench_python.sh   → results/bench/python.jsonl, results/python/policy_in_sb3.jsonl
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/sb3env
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet torch==2.15.0 stable-baselines3==2.9.2
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check mujoco==3.17.0
"$venv/bin/pip" install --quiet --disable-pip-version-check --force-reinstall --no-deps ./python
cargo build --release --quiet
py="$venv/bin/python"
out=results/bench/python.jsonl
: > "$out"
"$py" scripts/bench_python.py equivalence --obstacles 3 --out "$out"
"$py" scripts/bench_python.py equivalence --obstacles 0 --out "$out"
for pass in 1 2; do
  for n in 16 64; do
    "$py" scripts/bench_python.py overhead --throws 2048 --num-envs "$n" --threads 2 --out "$out"
  done
  "$py" scripts/bench_python.py sb3 --sb3-steps 2000 --out "$out"
done
pol=results/python/policy_in_sb3.jsonl
mkdir -p results/python
: > "$pol"
"$py" scripts/policy_in_sb3.py --run results/runs/sac_epr_milk_k3 --obstacles 3 --episodes 500 --out "$pol"
"$py" scripts/policy_in_sb3.py --run results/runs/sac_epr_milk_k0 --obstacles 0 --episodes 500 --out "$pol"
"$py" scripts/policy_in_sb3.py --run results/runs/td3_epr_milk_k0 --obstacles 0 --episodes 500 --out "$pol"
"$py" scripts/policy_in_sb3.py --run results/runs/ddpg_epr_milk_k0 --obstacles 0 --episodes 500 --out "$pol"
for k in 0 3 5; do
  "$py" scripts/policy_in_sb3.py --run results/runs/sac_pfr15_milk_mixed --obstacles "$k" --episodes 500 --out "$pol"
done
