#!/usr/bin/env bash
# Where one learner update's time goes: `perf record` over `bench learner` (one thread, PFR), the
# self time by symbol into results/bench/profile_<algo>_pfr<grid>.txt with the command, commit,
# CPU and the update's speed in that run at its head. Needs perf; run it on an idle machine.
#
#   bash scripts/profile_update.sh [ALGO [GRID [SECONDS]]]     (default: sac 15 10)
set -euo pipefail
cd "$(dirname "$0")/.."
algo=${1:-sac} grid=${2:-15} seconds=${3:-10}
command -v perf > /dev/null || { echo "profile_update.sh: perf is not installed" >&2; exit 2; }
cargo build --release --quiet
bin=$(mktemp) data=$(mktemp)
trap 'rm -f "$bin" "$data"' EXIT
cp target/release/safethrow "$bin" && chmod +x "$bin"
args="bench learner --algo $algo --repr pfr --grid $grid --threads 1 --seconds $seconds"
# shellcheck disable=SC2086
speed=$(perf record -F 499 -g -o "$data" "$bin" $args 2>&1 | grep 'updates/s')
out=results/bench/profile_${algo}_pfr${grid}.txt
{
  echo "# perf record -F 499 -g safethrow $args"
  echo "# commit $(git rev-parse --short HEAD), $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(date -u +%F); nothing else of ours running"
  echo "# this run: $speed"
  echo "# perf report --no-children --sort symbol -g none: self time by symbol, of this process's samples"
  perf report -i "$data" --no-children --sort symbol -g none 2> /dev/null | grep '%' | grep -v '^#' | sed -n '1,40p'
} > "$out"
echo "wrote $out"
