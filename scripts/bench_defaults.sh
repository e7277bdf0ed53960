#!/usr/bin/env bash
# Training on defaults, with no thread flags, against the floors it could reach, in one go on a
# quiet machine (~8 min on 2 cores): `bench learner` for SAC-PFR15 and SAC-EPR (3 obstacles) at 1
# and 2 threads, `bench env --workers 1` for the throw, then a SAC-PFR15 run (mixed counts, 2500
# steps) and a SAC-EPR run (3 obstacles, 4000 steps) as a new user starts them. Rates from
# progress.csv after step 1000. PFR is held to the learner's best rate (the throw rides beside it);
# EPR to the two-core ceiling: two cores of time over a throw plus the cheaper update's core time.
#
#   bash scripts/bench_defaults.sh [BIN]   → results/fast_path/defaults.txt
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-target/release/safethrow}
out=${OUT:-results/fast_path/defaults.txt}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
ms() { "$B" bench learner --algo sac "$@" --seconds 5 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["ms_per_update"])'; }
rate() { # run dir → steps/s after step 1000
  python3 - "$1/progress.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
a = next(r for r in rows if int(r["step"]) >= 1000)
b = rows[-1]
print((int(b["step"]) - int(a["step"])) / (float(b["wall_s"]) - float(a["wall_s"])))
PY
}
pfr1=$(ms --repr pfr --grid 15 --threads 1)
pfr2=$(ms --repr pfr --grid 15 --threads 2)
epr1=$(ms --repr epr --obstacles 3 --threads 1)
epr2=$(ms --repr epr --obstacles 3 --threads 2)
throws=$("$B" bench env --workers 1 --obstacles 3 --seconds 10 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["throws_per_s"])')
"$B" --config configs/sac_pfr.json train --obstacles mixed --steps 2500 --eval-every 100000 --eval-episodes 50 --out "$tmp/pfr" > "$tmp/pfr.log"
"$B" --config configs/sac_epr.json train --obstacles 3 --steps 4000 --eval-every 100000 --eval-episodes 50 --out "$tmp/epr" > "$tmp/epr.log"
pfr_rate=$(rate "$tmp/pfr")
epr_rate=$(rate "$tmp/epr")
python3 - "$pfr1" "$pfr2" "$epr1" "$epr2" "$throws" "$pfr_rate" "$epr_rate" "$(grep -m1 '^threads' "$tmp/pfr.log")" "$(grep -m1 '^threads' "$tmp/epr.log")" "$(python3 -c "import json; t=json.load(open('$tmp/pfr/config.json'))['train']; print(t['workers'], t['learner_threads'], t['oversubscribe'])")" "$(python3 -c "import json; t=json.load(open('$tmp/epr/config.json'))['train']; print(t['workers'], t['learner_threads'], t['oversubscribe'])")" <<'PY' | tee "$out"
import sys
pfr1, pfr2, epr1, epr2, throws, pfr_rate, epr_rate = map(float, sys.argv[1:8])
pfr_log, epr_log, pfr_cfg, epr_cfg = sys.argv[8:12]
throw_ms = 1000 / throws
pfr_best = 1000 / min(pfr1, pfr2)
epr_ceiling = 2000 / (throw_ms + min(epr1, 2 * epr2))
print(f"# bash scripts/bench_defaults.sh")
print(f"bench learner SAC-PFR15: {pfr1:.1f} ms (1 thread), {pfr2:.1f} ms (2): best {pfr_best:.1f} updates/s")
print(f"bench learner SAC-EPR K3: {epr1:.2f} ms (1 thread), {epr2:.2f} ms (2 = {2 * epr2:.2f} ms of core time)")
print(f"bench env --workers 1 --obstacles 3: {throws:.0f} throws/s ({throw_ms:.2f} ms a throw)")
print(f"SAC-PFR15 on defaults: {pfr_log} | config.json train (workers, learner_threads, oversubscribe): {pfr_cfg}")
print(f"  {pfr_rate:.1f} steps/s = {pfr_rate / pfr_best:.2f} of the learner's best rate (target >= 0.85)")
print(f"SAC-EPR K3 on defaults: {epr_log} | config.json train: {epr_cfg}")
print(f"  {epr_rate:.1f} steps/s = {epr_rate / epr_ceiling:.2f} of the two-core ceiling {epr_ceiling:.1f} = 2 cores / ({throw_ms:.2f} + {min(epr1, 2 * epr2):.2f} ms) (target >= 0.85)")
PY
