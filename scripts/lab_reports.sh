#!/usr/bin/env bash
# Rebuilds the lab-workspace preset's reports from whatever cells are done: its Table I and grid
# ablation CSVs (`sweep collect`), both presets side by side (`report presets`, Table I and the
# grid ablation) and the paper's claims on it (`report claims`). Cheap (seconds): run it after
# each finished cell; every file it writes names the command and the commit that made it.
#
#   bash scripts/lab_reports.sh [BINARY]      (default: target/release/safethrow)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/safethrow}
[[ -x $bin ]] || { echo "lab_reports.sh: binary $bin not found: run cargo build --release first" >&2; exit 2; }

mkdir -p results/table1_lab results/grid_ablation_lab
"$bin" sweep collect configs/sweeps/table1_lab.json --csv results/table1_lab/collect.csv
"$bin" sweep collect configs/sweeps/grid_ablation_lab.json --csv results/grid_ablation_lab/collect.csv

# How many of the preset's EPR and PFR cells are in, for the claims' heading.
read -r epr_done pfr_done < <(python3 - <<'EOF'
import csv
rows = list(csv.DictReader(open("results/table1_lab/collect.csv")))
print(*(len({r["cell"] for r in rows if r["representation"] == k}) for k in ("epr", "pfr")))
EOF
)
"$bin" report presets --left results/table1/collect.csv --right results/table1_lab/collect.csv \
  --left-grid results/grid_ablation/collect.csv --right-grid results/grid_ablation_lab/collect.csv \
  --out results/table1_lab/presets.md
"$bin" report claims --csv results/table1_lab/collect.csv --grid-csv results/grid_ablation_lab/collect.csv \
  --title "the lab workspace ($epr_done of 36 EPR cells, $pfr_done of 9 PFR cells)" --out results/table1_lab/claims.md
