#!/usr/bin/env bash
# The Python package's tests: builds the extension module (python/, maturin + PyO3) into a
# virtual environment at target/pyvenv, then runs pytest on python/tests. Needs the MuJoCo
# set-up (scripts/setup_mujoco.sh) and the CLI binary the tests compare against (built here).
# SAFETHROW_WITH_SB3=1 also installs Stable-Baselines3 and torch (about 3 GB), so the SB3 tests
# run instead of being skipped.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="$root/target/pyvenv"
py="$venv/bin/python"

cargo build --release --quiet
if [ ! -x "$py" ]; then
  python3 -m venv "$venv"
fi
"$py" -m pip install --quiet --disable-pip-version-check "numpy>=1.24" "gymnasium>=1.0,<1.5" "pytest>=8"
if [ "${SAFETHROW_WITH_SB3:-0}" = 1 ]; then
  "$py" -m pip install --quiet --disable-pip-version-check "stable-baselines3==2.9.2" "torch==2.15.0"
fi
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./python
# From the repository root: python/ holds the package source, which must not shadow the
# installed package (that has the compiled module).
"$py" -m pytest -q -rs python/tests
