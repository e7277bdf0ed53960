#!/usr/bin/env bash
# Throws per second of named variants, alternating so a slow spell of the machine hits them
# alike: ROUNDS rounds, each running every variant once per object with `bench env`; prints the
# median and best rate per (variant, object), and each variant's ratio to the first.
#
#   bash scripts/bench_env_ab.sh ROUNDS "BENCH ENV ARGS" NAME=COMMAND...
#   bash scripts/bench_env_ab.sh 3 "--workers 1 --obstacles 3 --seconds 5" \
#     before=/tmp/safethrow-before "full=target/release/safethrow --config configs/full_simulation.json" \
#     fast=target/release/safethrow
# A COMMAND is a safethrow binary with any global options; `bench env ARGS --object O --json`
# is appended. OBJECTS (default "milk banana coke_can sneaker") picks the objects.
set -euo pipefail
rounds=$1 args=$2
shift 2
[ $# -ge 1 ] || { echo "bench_env_ab.sh: give at least one NAME=COMMAND" >&2; exit 2; }
objects=${OBJECTS:-milk banana coke_can sneaker}
log=$(mktemp)
for ((r = 1; r <= rounds; r++)); do
  for object in $objects; do
    for variant in "$@"; do
      name=${variant%%=*} cmd=${variant#*=}
      # shellcheck disable=SC2086
      rate=$($cmd bench env $args --object "$object" --json | python3 -c "import json,sys; print(json.load(sys.stdin)['throws_per_s'])")
      echo "$name $object $rate" >> "$log"
    done
  done
done
python3 - "$log" "$@" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
names = [v.split("=", 1)[0] for v in sys.argv[2:]]
objects = list(dict.fromkeys(o for _, o, _ in rows))
med = {(n, o): statistics.median(float(r) for m, p, r in rows if m == n and p == o) for n in names for o in objects}
print("| object | " + " | ".join(f"{n} throws/s (median, best)" for n in names) + " | " + " | ".join(f"{n} / {names[0]}" for n in names[1:]) + " |")
print("|---" * (1 + 2 * len(names) - 1) + "|")
for o in objects:
    cells = []
    for n in names:
        rs = sorted(float(r) for m, p, r in rows if m == n and p == o)
        cells.append(f"{statistics.median(rs):.1f}, {rs[-1]:.1f}")
    ratios = [f"{med[(n, o)] / med[(names[0], o)]:.2f}" for n in names[1:]]
    print(f"| {o} | " + " | ".join(cells) + " | " + " | ".join(ratios) + " |")
print(f"\n{len(rows) // max(1, len(names) * len(objects))} rounds")
PY
rm -f "$log"
