#!/usr/bin/env bash
# The learner's arithmetic floor beside its measured update (`safethrow bench floor`), for each
# algorithm on EPR (3 obstacles) and PFR-15, SAC on PFR grids 10/20/30, with MKL and with candle's
# gemm, on one and two learner threads. Two passes; one JSON line per run into
# results/bench/floor.jsonl (SAC-PFR15's lines keep their products, each with its time, and for
# the direct convolution kernel's products also BLAS's time for them). Run it on an idle machine
# (about 10 minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
out=results/bench/floor.jsonl
: > "$out"
run() { # pass blas threads args...
  local pass=$1 blas=$2 threads=$3; shift 3
  SAFETHROW_BLAS=$blas ./target/release/safethrow bench floor "$@" --threads "$threads" --seconds 3 --json \
    | python3 -c "import json,sys; d=json.load(sys.stdin); d['pass']=$pass
if d['algo'] != 'sac' or d['input'].get('side') != 15: d.pop('products')
print(json.dumps(d))" >> "$out"
}
for pass in 1 2; do
  for threads in 1 2; do
    for algo in sac td3 ddpg; do
      run $pass mkl $threads --algo $algo --repr epr
      run $pass mkl $threads --algo $algo --repr pfr --grid 15
    done
    for grid in 10 20 30; do run $pass mkl $threads --algo sac --repr pfr --grid $grid; done
    run $pass gemm $threads --algo sac --repr pfr --grid 15
  done
done
python3 - "$out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print(f"{'algo':5} {'input':28} {'blas':5} {'thr':>3} {'GFLOP':>6} {'floor ms':>9} {'bf16 floor':>10} {'update ms':>9} {'ratio':>6} {'best win':>8} {'ratio':>6}  pass")
for r in rows:
    i = r['input']
    name = f"EPR {i['dim']}" if i['kind'] == 'flat' else f"PFR {i['side']}x{i['side']}"
    bf16 = f"{r['floor_bf16_ms']:10.2f}" if r.get('floor_bf16_ms') is not None else f"{'-':>10}"
    print(f"{r['algo']:5} {name:28} {r['blas']:5} {r['threads']:>3} {r['gflop_per_update']:6.2f} {r['floor_ms']:9.2f} {bf16} {r['measured_ms']:9.2f} {r['measured_over_floor']:6.2f} {r['learner']['best_window_ms']:8.2f} {r['best_window_over_floor']:6.2f}  {r['pass']}")
PY
