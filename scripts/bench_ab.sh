#!/usr/bin/env bash
# Before/after comparison of learner updates on a noisy machine: the given safethrow binaries
# (e.g. copies built from two commits) run `bench learner` in turn, ROUNDS times each, so a slow
# spell of the machine hits them alike; prints each binary's median and best ms per update.
#
#   bash scripts/bench_ab.sh ROUNDS "BENCH LEARNER ARGS" BINARY...
#   bash scripts/bench_ab.sh 8 "--algo sac --repr pfr --grid 15 --threads 1 --seconds 2" /tmp/old /tmp/new
set -euo pipefail
rounds=$1 args=$2
shift 2
[ $# -ge 1 ] || { echo "bench_ab.sh: give at least one binary" >&2; exit 2; }
log=$(mktemp)
for ((r = 1; r <= rounds; r++)); do
  for bin in "$@"; do
    # shellcheck disable=SC2086
    ms=$("$bin" bench learner $args --json | python3 -c "import json,sys; print(json.load(sys.stdin)['ms_per_update'])")
    echo "$bin $ms" >> "$log"
  done
done
python3 - "$log" "$@" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
for b in sys.argv[2:]:
    ms = sorted(float(m) for n, m in rows if n == b)
    print(f"{b}: median {statistics.median(ms):.2f} ms, best {ms[0]:.2f} ms per update over {len(ms)} runs")
PY
rm -f "$log"
