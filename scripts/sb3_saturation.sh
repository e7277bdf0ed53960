#!/usr/bin/env bash
# Stable-Baselines3's own learners on the saturation diagnosis's variants, through the Python
# binding (scripts/sb3_saturation_check.py; SB3 2.9.2 and torch 2.15.0 from PyPI in
# target/pyvenv, made on first use with the extension built from this tree).
#
#   bash scripts/sb3_saturation.sh STEPS SEEDS "ALGOS" VARIANT ...
#   e.g. bash scripts/sb3_saturation.sh 4000 "0" "td3 ddpg" c_critic_encoder b_paper_state a_kernel_object
#
# One JSON line per 1000 steps into results/saturation/sb3/<variant>/<algo>-s<seed>.jsonl; a file
# that already holds its last step is skipped. `safethrow report saturation` reads them.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:?usage: sb3_saturation.sh STEPS SEEDS ALGOS VARIANT ...}
seeds=$2
algos=$3
shift 3
py=target/pyvenv/bin/python
if ! "$py" -c "import stable_baselines3, torch, safethrow" 2>/dev/null; then
  python3 -m venv target/pyvenv
  "$py" -m pip install --quiet --disable-pip-version-check "numpy>=1.24" "gymnasium>=1.0,<1.5" "stable-baselines3==2.9.2" "torch==2.15.0"
  "$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./python
fi
for variant in "$@"; do
  mkdir -p "results/saturation/sb3/$variant"
  for algo in $algos; do
    for seed in $seeds; do
      out="results/saturation/sb3/$variant/$algo-s$seed.jsonl"
      if [ -f "$out" ] && tail -n 1 "$out" | grep -q "\"step\": $steps,"; then continue; fi
      "$py" scripts/sb3_saturation_check.py --algo "$algo" --seed "$seed" --steps "$steps" \
        --config "configs/saturation/$variant.json" > "$out.tmp"
      mv "$out.tmp" "$out"
      echo "done: sb3 $variant $algo seed $seed"
    done
  done
done
