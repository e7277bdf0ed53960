#!/usr/bin/env bash
# Installs MuJoCo 3.17.0 (the version mujoco-rs 7.0.0 binds) into .mujoco/ of this repo.
# Source: the official PyPI wheel mujoco==3.17.0, which ships libmujoco.so.3.17.0 and the C headers.
# Only pip is needed (any local Python version: the platform and Python tags are fixed, binary only).
# Idempotent: a second run checks what is there and does nothing.
set -euo pipefail

VERSION=3.17.0
WHEEL=mujoco-3.17.0-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl
SHA256=d66928d86a2d1b601bbaa4dc11db50214d17d5301bb8afd84721313b67ff0874

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="$root/.mujoco"
lib="$dest/lib/libmujoco.so.$VERSION"

if [ -f "$lib" ] && [ -L "$dest/lib/libmujoco.so" ] && [ -f "$dest/include/mujoco/mujoco.h" ]; then
  echo "setup_mujoco: MuJoCo $VERSION already installed in $dest (nothing to do)"
  exit 0
fi

if [ "$(uname -sm)" != "Linux x86_64" ]; then
  echo "setup_mujoco: only Linux x86_64 is supported by this script (found $(uname -sm))" >&2
  exit 1
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
. "$root/scripts/pypi_wheel.sh"
fetch_pinned_wheel setup_mujoco "mujoco==$VERSION" "$WHEEL" "$SHA256" "$tmp"

echo "setup_mujoco: unpacking libmujoco.so.$VERSION and headers into $dest"
"$py" - "$tmp/$WHEEL" "$tmp/unpacked" <<'PY'
import sys, zipfile
wheel, out = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    members = [m for m in z.namelist()
               if m.startswith("mujoco/include/") or m.startswith("mujoco/libmujoco.so")]
    z.extractall(out, members)
PY

rm -rf "$dest"
mkdir -p "$dest/lib"
cp "$tmp/unpacked/mujoco/libmujoco.so.$VERSION" "$dest/lib/"
ln -s "libmujoco.so.$VERSION" "$dest/lib/libmujoco.so"
cp -r "$tmp/unpacked/mujoco/include" "$dest/include"
echo "$VERSION $SHA256" > "$dest/VERSION"
echo "setup_mujoco: done: $lib"
