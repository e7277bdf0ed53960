#!/usr/bin/env bash
# Issue 9 §4.3, learning parity of bf16: SAC-PFR15 on mixed obstacle counts, seeds 0-2, 20k steps
# each, in f32 and in bf16 (emulated where the CPU has no bf16 instructions: the same rounding),
# every policy on the same 500 held-out test scenes per count. Cells run seed by seed, f32 then
# bf16, so an interrupted run leaves matched pairs; rerunning continues from the checkpoints.
# Ends with one CSV per precision and parity.csv: mean success over the seeds both finished, per
# obstacle count and over all counts (the issue asks for a difference within 0.03).
#
#   [SAFETHROW=binary] bash scripts/precision_parity.sh [bf16|bf16_emulated]   (default: bf16_emulated)
set -euo pipefail
cd "$(dirname "$0")/.."
low=${1:-bf16_emulated}
# SAFETHROW=<binary> runs a copy, so rebuilding the tree meanwhile cannot swap it between cells.
st=${SAFETHROW:-}
[ -z "$st" ] && { cargo build --release --quiet; st=./target/release/safethrow; }
run_opts=(--workers 1 --learner-threads 2 --oversubscribe)
for seed in 0 1 2; do
  for p in f32 "$low"; do
    echo "[$(date -u +%H:%M:%S)] $p seed $seed"
    $st sweep run "configs/sweeps/precision_parity_$p.json" --cells "sac-pfr15-kmixed-milk-s$seed" "${run_opts[@]}"
  done
done
out=results/precision
mkdir -p "$out"
for p in f32 "$low"; do
  $st sweep collect "configs/sweeps/precision_parity_$p.json" --csv "$out/parity_$p.csv"
done
python3 - "$out/parity_f32.csv" "$out/parity_$low.csv" "$out/parity.csv" <<'PY'
import csv, sys
def success(path):
    return {(int(r["obstacles"]), int(r["seed"])): float(r["success_rate"]) for r in csv.DictReader(open(path))}
f, b = success(sys.argv[1]), success(sys.argv[2])
# Matched pairs only: a seed counts where both precisions finished it.
pairs = sorted(set(f) & set(b))
counts = sorted({k for k, _ in pairs})
rows = [(str(k), [p for p in pairs if p[0] == k]) for k in counts] + [("all", pairs)]
with open(sys.argv[3], "w", newline="") as fh:
    w = csv.writer(fh)
    w.writerow(["obstacles", "seeds", "f32_mean_success", "bf16_mean_success", "bf16_minus_f32"])
    for name, ps in rows:
        if not ps:
            continue
        mf, mb = sum(f[p] for p in ps) / len(ps), sum(b[p] for p in ps) / len(ps)
        seeds = " ".join(str(s) for s in sorted({s for _, s in ps}))
        w.writerow([name, seeds, f"{mf:.4f}", f"{mb:.4f}", f"{mb - mf:+.4f}"])
        print(f"{name} obstacles, seeds {seeds}: f32 {mf:.3f}, bf16 {mb:.3f}, difference {mb - mf:+.3f}")
PY
