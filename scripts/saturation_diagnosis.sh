#!/usr/bin/env bash
# Why do TD3 and DDPG saturate on the potential field? Short `--sync` runs (bit-reproducible from
# the seed) of each variant in configs/saturation/ × algorithm × seed, validated every 1000 steps
# on 100 validation scenes, then `safethrow report saturation` over all of them.
#
#   bash scripts/saturation_diagnosis.sh [JOBS] [VARIANT ...]
#
# JOBS runs go side by side (default 2: one per core; each run is one thread). Finished runs are
# skipped and interrupted ones resume from their checkpoint, so the script can be rerun until
# everything is there. Runs land in results/saturation/runs/<variant>/<algo>-s<seed>/; the table
# in results/saturation/diagnosis.{csv,md}. SAC is the control; the pre-tanh penalty (d) applies
# to the deterministic actors only.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${1:-2}
shift || true
variants=("$@")
[ ${#variants[@]} -gt 0 ] || variants=(a_kernel_object b_paper_state c_critic_encoder d_preact_penalty)
# SAFETHROW_BIN pins the binary (a copy keeps runs in flight on one build while target/ changes).
bin=${SAFETHROW_BIN:-target/release/safethrow}
[ -n "${SAFETHROW_BIN:-}" ] || cargo build --release --quiet
out=results/saturation/runs

one() {
  local variant=$1 algo=$2 seed=$3
  local dir="$out/$variant/$algo-s$seed" steps
  steps=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['train']['steps'])" "configs/saturation/$variant.json")
  if [ -f "$dir/eval.csv" ] && tail -n 1 "$dir/eval.csv" | grep -q "^$steps,"; then
    return 0
  fi
  mkdir -p "$dir"
  if [ -f "$dir/checkpoint.safetensors" ]; then
    "$bin" train --resume "$dir" --steps "$steps" >"$dir/train.log" 2>&1
  else
    "$bin" --config "configs/saturation/$variant.json" train --algo "$algo" --seed "$seed" --sync \
      --out "$dir" --force >"$dir/train.log" 2>&1
  fi
  echo "done: $variant $algo seed $seed"
}
export -f one
export bin out

# The deterministic actors first (the question), SAC (the control, and the slowest) last.
for algo in td3 ddpg sac; do
  for variant in "${variants[@]}"; do
    [ "$variant" = d_preact_penalty ] && [ "$algo" = sac ] && continue
    for seed in 0 1; do
      echo "$variant $algo $seed"
    done
  done
done | xargs -P "$jobs" -L 1 bash -c 'one "$@"' _

"$bin" report saturation --runs "$out" --out results/saturation
