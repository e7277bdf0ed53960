#!/usr/bin/env bash
# The lab-workspace preset's budget pilots (results/lab_workspace/README.md, "The pilot"): seed 100,
# milk, validated every 5000 steps on 500 validation scenes, no test scene read.
# The *-ent0.05 pilots repeat SAC's with its entropy coefficient started at 0.05 instead of 1.0
# (configs/entropy/; results/lab_workspace/README.md, "SAC's slow start").
# Usage: bash scripts/lab_pilot.sh [BINARY] [NAMES...]
#   names: sac-epr-k3 td3-epr-k3 sac-pfr15-kmixed sac-epr-k3-ent0.05 sac-pfr15-kmixed-ent0.05
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-target/release/safethrow}"
shift || true
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(sac-epr-k3 td3-epr-k3)
pfr_args=(--algo sac --repr pfr --grid 15 --obstacles mixed --workers 1 --learner-threads 2 --oversubscribe)
for name in "${names[@]}"; do
  config=configs/lab_workspace.json
  case "$name" in
    sac-epr-k3) steps=100000 args=(--algo sac --repr epr --obstacles 3) ;;
    td3-epr-k3) steps=100000 args=(--algo td3 --repr epr --obstacles 3) ;;
    sac-pfr15-kmixed) steps=250000 args=("${pfr_args[@]}") ;;
    sac-epr-k3-ent0.05) steps=20000 args=(--algo sac --repr epr --obstacles 3) config=configs/entropy/lab_workspace_init_ent_0.05.json ;;
    sac-pfr15-kmixed-ent0.05) steps=15000 args=("${pfr_args[@]}") config=configs/entropy/lab_workspace_init_ent_0.05.json ;;
    *) echo "lab_pilot: unknown pilot '$name' (sac-epr-k3, td3-epr-k3, sac-pfr15-kmixed, sac-epr-k3-ent0.05, sac-pfr15-kmixed-ent0.05)" >&2; exit 1 ;;
  esac
  out="results/lab_workspace/pilot/$name-s100"
  if [ -f "$out/checkpoint.safetensors" ]; then
    "$bin" train --resume "$out" --steps "$steps"
  else
    "$bin" train --config "$config" "${args[@]}" --steps "$steps" --seed 100 --eval-every 5000 --eval-episodes 500 --out "$out"
  fi
done
