#!/usr/bin/env bash
# Real training runs on one simulation worker, the learner on 1 and on 2 threads (the second
# oversubscribes: a worker needs a fraction of a core at the learner's pace): SAC-PFR15 on mixed
# counts and SAC-EPR with 3 obstacles, milk. Steps/s from progress.csv after the first 1000
# steps, into results/bench/real_runs/ (summary.txt holds the rates). Idle machine, about 8 minutes.
#
#   bash scripts/bench_real_runs.sh [PFR_STEPS [EPR_STEPS]]
set -euo pipefail
cd "$(dirname "$0")/.."
pfr_steps=${1:-3000}
epr_steps=${2:-6000}
cargo build --release --quiet
out=results/bench/real_runs
mkdir -p "$out"
run() { # name steps args...
  local name=$1 steps=$2; shift 2
  ./target/release/safethrow train "$@" --steps "$steps" --workers 1 --out "$out/$name" --force > /dev/null
  python3 - "$out/$name/progress.csv" "$name" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
first = next(r for r in rows if int(r["step"]) >= 1000)
last = rows[-1]
rate = (int(last["step"]) - int(first["step"])) / (float(last["wall_s"]) - float(first["wall_s"]))
print(f"{sys.argv[2]:24} {rate:7.1f} steps/s after step {first['step']} (to {last['step']})")
PY
}
{
echo "# bash scripts/bench_real_runs.sh ($pfr_steps PFR / $epr_steps EPR steps), commit $(git rev-parse --short HEAD), $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(date -u +%F)"
run sac_pfr15_learner1 "$pfr_steps" --config configs/sac_pfr.json --obstacles mixed --learner-threads 1
run sac_pfr15_learner2 "$pfr_steps" --config configs/sac_pfr.json --obstacles mixed --learner-threads 2 --oversubscribe
run sac_epr_k3_learner1 "$epr_steps" --config configs/sac_epr.json --obstacles 3 --learner-threads 1
run sac_epr_k3_learner2 "$epr_steps" --config configs/sac_epr.json --obstacles 3 --learner-threads 2 --oversubscribe
} | tee "$out/summary.txt"
# The run folders keep config.json and progress.csv; the weights are not evidence.
rm -f "$out"/*/checkpoint.safetensors "$out"/*/policy.safetensors "$out"/*/critic.safetensors
