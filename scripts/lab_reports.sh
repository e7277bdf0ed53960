#!/usr/bin/env bash
# Rebuilds the lab-workspace preset's reports from whatever cells are done: its Table I and grid
# ablation CSVs (`sweep collect`), the grid ablation's own tables and curves (`report grid`), both
# presets side by side (`report presets`, Table I and the grid ablation), the paper's claims on it
# (`report claims`) and, once its cells exist, the same with SAC's entropy coefficient started at
# 0.05 in SAC's place (`report claims --substitute`). Cheap
# (seconds): run it after each finished cell; every file it writes names the command and the
# commit that made it.
#
#   bash scripts/lab_reports.sh [BINARY]      (default: target/release/safethrow)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/safethrow}
[[ -x $bin ]] || { echo "lab_reports.sh: binary $bin not found: run cargo build --release first" >&2; exit 2; }

mkdir -p results/table1_lab results/grid_ablation_lab
"$bin" sweep collect configs/sweeps/table1_lab.json --csv results/table1_lab/collect.csv
"$bin" sweep collect configs/sweeps/grid_ablation_lab.json --csv results/grid_ablation_lab/collect.csv

# How many EPR and PFR cells a collected CSV holds, for the claims' headings.
cells_done() {
  python3 - "$1" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(*(len({r["cell"] for r in rows if r["representation"] == k}) for k in ("epr", "pfr")))
EOF
}
read -r epr_done pfr_done < <(cells_done results/table1_lab/collect.csv)
"$bin" report grid --csv results/grid_ablation_lab/collect.csv --sweep configs/sweeps/grid_ablation_lab.json \
  --paper configs/paper/grid_ablation.csv --out results/grid_ablation_lab/
"$bin" report presets --left results/table1/collect.csv --right results/table1_lab/collect.csv \
  --left-grid results/grid_ablation/collect.csv --right-grid results/grid_ablation_lab/collect.csv \
  --out results/table1_lab/presets.md
"$bin" report claims --csv results/table1_lab/collect.csv --grid-csv results/grid_ablation_lab/collect.csv \
  --title "the lab workspace ($epr_done of 36 EPR cells, $pfr_done of 9 PFR cells)" --out results/table1_lab/claims.md

# SAC with its entropy coefficient started at 0.05 (results/lab_workspace/README.md, "SAC's slow
# start"), once any of its cells is done: against Table I's SAC, and the claims with it in SAC's place.
if compgen -G "results/sweeps/table1_lab_sac_ent0.05/*/evaluation.csv" >/dev/null; then
  r=results/table1_lab_sac_ent0.05
  mkdir -p $r
  "$bin" sweep collect configs/sweeps/table1_lab_sac_ent0.05.json --csv $r/collect.csv
  read -r epr_done pfr_done < <(cells_done $r/collect.csv)
  "$bin" report claims --csv results/table1_lab/collect.csv --substitute $r/collect.csv --substitute-name "SAC, init 0.05" \
    --title "the lab workspace, SAC's entropy coefficient started at 0.05 ($epr_done of 12 SAC-EPR cells, $pfr_done of 3 SAC-PFR15; TD3 and DDPG from Table I)" --out $r/claims.md
fi
