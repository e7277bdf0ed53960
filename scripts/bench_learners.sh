#!/usr/bin/env bash
# The learner-speed table of the README: `safethrow bench learner` for each algorithm and
# representation, 1 and 2 threads, with MKL (if scripts/setup_mkl.sh ran) and with candle's gemm
# kernels. Writes results/bench/learner.jsonl (one JSON object per line). Run on an idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/safethrow
out=results/bench/learner.jsonl
seconds="${SECONDS_PER_BENCH:-6}"
mkdir -p results/bench
: > "$out"
run() { # blas, then bench arguments
  local blas="$1"; shift
  SAFETHROW_BLAS="$blas" "$bin" bench learner "$@" --seconds "$seconds" --json \
    | python3 -c "import json,sys; d=json.load(sys.stdin); d['blas_requested']='$blas'; print(json.dumps(d))" >> "$out"
  tail -1 "$out" | python3 -c "import json,sys; d=json.load(sys.stdin); print(d['blas'], d['algo'], d['input'], d['threads'], 'threads:', round(d['updates_per_s'],1), 'updates/s')"
}
for threads in 1 2; do
  for blas in mkl gemm; do
    run "$blas" --algo sac --repr epr --obstacles 0 --threads "$threads"
    run "$blas" --algo sac --repr epr --obstacles 3 --threads "$threads"
    run "$blas" --algo td3 --repr epr --obstacles 0 --threads "$threads"
    run "$blas" --algo ddpg --repr epr --obstacles 0 --threads "$threads"
    run "$blas" --algo sac --repr pfr --grid 15 --threads "$threads"
  done
done
for grid in 10 20 30; do run mkl --algo sac --repr pfr --grid "$grid" --threads 1; done
run mkl --algo td3 --repr pfr --grid 15 --threads 1
