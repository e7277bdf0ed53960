#!/usr/bin/env bash
# Learner speed side by side with Stable-Baselines3, in one run on one machine: SB3's train() on
# the paper's networks (scripts/bench_vs_sb3.py; torch and SB3 from PyPI in a virtual environment
# under target/, made on first use) on 1 and 2 torch threads, then `safethrow bench learner` on the
# same shapes: MKL and candle's gemm on 1 and 2 threads, and for PFR also with
# reuse_critic_features off (SB3's order). One JSON line per measurement into
# results/bench/vs_sb3[_NAME].jsonl and a table of updates/s with the ratios. Idle machine, ~8 minutes.
#
#   bash scripts/bench_vs_sb3.sh [SECONDS [NAME]]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-8}
venv=target/sb3env
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet torch==2.15.0 stable-baselines3==2.9.2
fi
cargo build --release --quiet
out=results/bench/vs_sb3${2:+_$2}.jsonl
: > "$out"
for t in 1 2; do "$venv/bin/python" scripts/bench_vs_sb3.py --threads "$t" --seconds "$secs" >> "$out"; done
nofeat=$(mktemp --suffix .json)
echo '{"learner": {"reuse_critic_features": false}}' > "$nofeat"
ours() { # label blas threads config args...
  local label=$1 blas=$2 threads=$3 config=$4; shift 4
  SAFETHROW_BLAS=$blas ./target/release/safethrow ${config:+--config "$config"} bench learner "$@" --threads "$threads" --seconds "$secs" --json \
    | python3 -c "import json,sys; d=json.load(sys.stdin); d['tool']='safethrow'; d['variant']='$label'; print(json.dumps(d))" >> "$out"
}
for algo in sac td3 ddpg; do
  for repr in epr pfr; do
    for t in 1 2; do
      ours mkl mkl $t "" --algo $algo --repr $repr --grid 15 --obstacles 3
      ours gemm gemm $t "" --algo $algo --repr $repr --grid 15 --obstacles 3
    done
    if [ $repr = pfr ]; then ours mkl-no-reuse mkl 2 "$nofeat" --algo $algo --repr $repr --grid 15; fi
  done
done
rm -f "$nofeat"
python3 - "$out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
def key(r):
    rep = r.get("repr") or ("pfr" if r["input"]["kind"] == "grid" else "epr")
    return r["algo"], rep
sb3 = {(key(r), r["threads"]): r["updates_per_s"] for r in rows if r["tool"] == "sb3"}
print(f"{'update':10} {'SB3 1 thr':>9} {'SB3 2 thr':>9}  {'ours':22} {'upd/s':>7} {'÷ SB3 best':>10}")
for r in rows:
    if r["tool"] != "safethrow":
        continue
    k = key(r)
    best = max(sb3.get((k, 1), 0), sb3.get((k, 2), 0))
    print(f"{k[0]+'-'+k[1]:10} {sb3.get((k, 1), float('nan')):9.1f} {sb3.get((k, 2), float('nan')):9.1f}  {r['variant']+' '+str(r['threads'])+' thr':22} {r['updates_per_s']:7.1f} {r['updates_per_s']/best:10.2f}")
PY
