#!/usr/bin/env bash
# Thread plans on this machine: short SAC-EPR (3 obstacles) and SAC-PFR15 (mixed counts) runs
# under each plan, then `bench learner` at 1 and 2 threads for the floor; on a quiet machine.
#
#   bash scripts/thread_plans.sh   → results/fast_path/thread_plans.txt
set -euo pipefail
cd "$(dirname "$0")/.."
B=target/release/safethrow
out=${OUT:-results/fast_path/thread_plans.txt}
: > $out
for plan in "--workers 1 --learner-threads 1" "--workers 1 --learner-threads 2 --oversubscribe" "--workers 2 --learner-threads 1 --oversubscribe"; do
  rm -rf /tmp/plan_epr; $B --config configs/sac_epr.json train --obstacles 3 --steps 4000 $plan --eval-every 100000 --out /tmp/plan_epr --force > /dev/null 2>&1
  echo "epr [$plan]: $(tail -1 /tmp/plan_epr/progress.csv | cut -d, -f1,2,12,13)" >> $out
done
for plan in "--workers 1 --learner-threads 1" "--workers 1 --learner-threads 2 --oversubscribe"; do
  rm -rf /tmp/plan_pfr; $B --config configs/sac_pfr.json train --obstacles mixed --steps 2500 $plan --eval-every 100000 --out /tmp/plan_pfr --force > /dev/null 2>&1
  echo "pfr [$plan]: $(tail -1 /tmp/plan_pfr/progress.csv | cut -d, -f1,2,12,13)" >> $out
done
echo "learner epr t1: $($B bench learner --algo sac --repr epr --obstacles 3 --threads 1 --seconds 4 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["ms_per_update"])') ms" >> $out
echo "learner epr t2: $($B bench learner --algo sac --repr epr --obstacles 3 --threads 2 --seconds 4 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["ms_per_update"])') ms" >> $out
echo "learner pfr t1: $($B bench learner --algo sac --repr pfr --grid 15 --threads 1 --seconds 4 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["ms_per_update"])') ms" >> $out
echo "learner pfr t2: $($B bench learner --algo sac --repr pfr --grid 15 --threads 2 --seconds 4 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["ms_per_update"])') ms" >> $out
