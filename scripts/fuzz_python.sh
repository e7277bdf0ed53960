#!/usr/bin/env bash
# The long run of the Python arguments' fuzz test (python/tests/test_fuzz_args.py) for MINUTES,
# in the virtual environment `scripts/test_python.sh` builds (run that first).
#   bash scripts/fuzz_python.sh MINUTES [SEED]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
minutes="${1:?usage: scripts/fuzz_python.sh MINUTES [SEED]}"
case "$minutes" in ''|*[!0-9.]*) echo "scripts/fuzz_python.sh: MINUTES must be a number, got '$minutes'" >&2; exit 2;; esac
py="$root/target/pyvenv/bin/python"
[ -x "$py" ] || { echo "scripts/fuzz_python.sh: $py is missing: run bash scripts/test_python.sh first" >&2; exit 2; }
export SAFETHROW_FUZZ_SECONDS="$(awk -v m="$minutes" 'BEGIN { print m * 60 }')"
export SAFETHROW_FUZZ_SEED="${2:-1}"
"$py" -m pytest -q -s python/tests/test_fuzz_args.py
