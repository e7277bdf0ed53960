#!/usr/bin/env bash
# What a throw on the other core costs the learner: `bench learner` (SAC-EPR, 3 obstacles, one
# thread) pinned to core 0, alone and with `bench env --workers 1` pinned to core 1 beside it,
# alternating ROUNDS times (this VM drifts by 10 % within a minute, so only pairs taken next to
# each other compare). Needs two cores and a quiet machine.
#
#   bash scripts/bench_contention.sh [ROUNDS] [BIN]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
B=${2:-target/release/safethrow}
learner() { taskset -c 0 "$B" bench learner --algo sac --repr epr --obstacles 3 --threads 1 --seconds 5 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["ms_per_update"])'; }
echo "round,alone_ms,beside_env_ms,ratio"
for ((r = 1; r <= rounds; r++)); do
  alone=$(learner)
  taskset -c 1 "$B" bench env --workers 1 --obstacles 3 --seconds 8 > /dev/null &
  env_pid=$!
  sleep 0.5
  beside=$(learner)
  wait "$env_pid"
  python3 -c "print(f'$r,{$alone:.3f},{$beside:.3f},{$beside / $alone:.3f}')"
done
