#!/usr/bin/env bash
# Regenerates the task's evidence on the current scene, in the order the README uses it: the
# contact statistics, the arc study and the oracle tables (the shipped task and, for before/after,
# the overhand alternative in configs/overhand_high_release.json), the demonstration-kernel
# baseline, and the EPR learning runs (milk) with their per-object evaluation grids, curves and
# the kernel on the same held-out scenes. Resumable: a piece whose output exists is skipped (run
# with --force after changing the scene to start over), an interrupted run continues from its
# checkpoint. Takes both cores for about an hour on the 2-core machine; run nothing beside it
# whose timing matters. The PFR run and Table I come from the experiments issue's sweeps.
#
#   bash scripts/regenerate_task_evidence.sh [--force]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
st=./target/release/safethrow
log() { echo "[$(date -u +%H:%M:%S)] $*"; }
runs=(sac_epr_milk_k0 td3_epr_milk_k0 ddpg_epr_milk_k0 sac_epr_milk_k3)
if [ "${1:-}" = "--force" ]; then
  rm -f results/physics/drop.txt results/physics/drop.json results/physics/arcs_*.json results/oracle/*.json results/baseline/summary.csv
  for name in "${runs[@]}"; do rm -rf "results/runs/$name"; done
fi
mkdir -p results/physics results/oracle results/baseline results/runs

# Writes stdout of the command to FILE only when it finishes (a killed piece leaves nothing).
piece() {
  local file=$1; shift
  [ -s "$file" ] && return 0
  log "$file"
  "$@" > "$file.tmp" && mv "$file.tmp" "$file"
}

piece results/physics/drop.txt $st bench drop --episodes 500
piece results/physics/drop.json $st bench drop --episodes 500 --json
for k in 1 3 5; do
  piece results/physics/arcs_milk_k$k.json $st bench arcs --obstacles $k --scenes 400 --json
  piece results/physics/arcs_overhand_milk_k$k.json $st --config configs/overhand_high_release.json bench arcs --obstacles $k --scenes 400 --json
done
for k in 0 1 3 5; do
  piece results/oracle/milk_k$k.json $st oracle --episodes 400 --obstacles $k --seed 10000 --budget 1000 --json
done
for k in 0 1 3 5; do
  piece results/oracle/overhand_milk_k$k.json $st --config configs/overhand_high_release.json oracle --episodes 400 --obstacles $k --seed 10000 --budget 1000 --json
done
if [ ! -s results/baseline/summary.csv ]; then
  log "baseline"
  $st baseline --out results/baseline > results/baseline/stdout.txt
fi

# name, config, obstacles, steps
specs=(
  "sac_epr_milk_k0 configs/sac_epr.json 0 30000"
  "td3_epr_milk_k0 configs/td3_epr.json 0 30000"
  "ddpg_epr_milk_k0 configs/ddpg_epr.json 0 30000"
  "sac_epr_milk_k3 configs/sac_epr.json 3 50000"
)
for r in "${specs[@]}"; do
  read -r name config k steps <<< "$r"
  dir=results/runs/$name
  [ -s "$dir/eval_grid_demo.csv" ] && continue
  if [ -s "$dir/checkpoint.safetensors" ]; then
    log "$name: resuming"
    $st train --resume "$dir" --steps "$steps" > /dev/null || true
  else
    log "$name: training $steps steps"
    $st --config "$config" train --obstacles "$k" --steps "$steps" --out "$dir" --force > /dev/null
  fi
  log "$name: evaluating"
  $st eval --run "$dir" --objects milk,banana,coke_can,sneaker --obstacles "$k" --episodes 500 > "$dir/eval_grid.txt"
  $st plot --run "$dir" --out "$dir/curve.png" > /dev/null
  # Last: its file marks the run done.
  $st eval --run "$dir" --objects milk,banana,coke_can,sneaker --obstacles "$k" --episodes 500 --demo > "$dir/eval_grid_demo.txt"
done
log "done"
