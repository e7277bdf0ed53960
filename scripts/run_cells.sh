#!/usr/bin/env bash
# Runs sweep cells one after another and, with --commit, commits each cell's folder as soon as it
# is done, so a finished cell survives a session that ends mid-queue (checkpoints do not outlive
# the machine; committed cells do).
#
#   bash scripts/run_cells.sh BINARY SWEEP.json [--commit] [--after PID] CELL...
#
# BINARY is a copy of target/release/safethrow (a rebuild during the queue must not change the
# binary under a running cell). --after waits for process PID to end first (a cell already
# running). A cell that is already done is not trained again, only committed.
set -euo pipefail

die() { echo "run_cells.sh: $*" >&2; exit 2; }
[[ $# -ge 3 ]] || die "usage: run_cells.sh BINARY SWEEP.json [--commit] [--after PID] CELL..."
bin=$1 sweep=$2
shift 2
[[ -x $bin ]] || die "binary $bin not found or not executable"
[[ -f $sweep ]] || die "sweep file $sweep not found"
commit=0 after=
while [[ $# -gt 0 && $1 == --* ]]; do
  case $1 in
    --commit) commit=1; shift ;;
    --after) [[ $# -ge 2 ]] || die "--after needs a PID"; after=$2; shift 2 ;;
    *) die "unknown option $1" ;;
  esac
done
[[ $# -gt 0 ]] || die "no cells given"
out=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["out"])' "$sweep") || die "cannot read \"out\" from $sweep"

if [[ -n $after ]]; then
  while kill -0 "$after" 2>/dev/null; do sleep 30; done
fi

# "milk 1.000/0.996/0.978/0.960" at the cell's evaluated counts, from its evaluation.csv.
summary() {
  python3 - "$1/evaluation.csv" <<'EOF'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["object"] == "milk"]
print("milk " + "/".join(f'{float(r["success_rate"]):.3f}' for r in rows)
      + " at " + "/".join(r["obstacles"] for r in rows) + " obstacles")
EOF
}

commit_cell() {
  local dir=$1 msg=$2
  git add -- "$dir"
  # The foreground may be committing too: wait out its index lock.
  for _ in $(seq 60); do
    if git commit -q -m "$msg" -- "$dir"; then return 0; fi
    sleep 5
  done
  echo "run_cells.sh: could not commit $dir" >&2
  return 1
}

for cell in "$@"; do
  dir=$out/$cell
  start=$(date +%s)
  echo "$(date -u +%FT%TZ) $cell: start"
  if ! "$bin" sweep run "$sweep" --cells "$cell"; then
    echo "run_cells.sh: cell $cell failed; the queue stops" >&2
    exit 1
  fi
  [[ -f $dir/evaluation.csv ]] || die "cell $cell ended without $dir/evaluation.csv"
  took=$(( $(date +%s) - start ))
  echo "$(date -u +%FT%TZ) $cell: done in $took s"
  if [[ $commit == 1 ]] && [[ -n $(git status --porcelain -- "$dir") ]]; then
    name=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["name"])' "$sweep")
    commit_cell "$dir" "$name: $cell done ($(summary "$dir"); queue wall time $took s)"
  fi
done
