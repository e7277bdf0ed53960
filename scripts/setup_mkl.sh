#!/usr/bin/env bash
# Optional: installs Intel MKL 2026.2.0 (single-dynamic-library build, sequential layer) into
# .mkl/lib of this repo, from the official PyPI wheel `mkl` (binary only). When it is there,
# safethrow's dense layers call MKL's cblas_sgemm (loaded at run time, ~2.5x candle's gemm on this
# class of CPU); when it is not, they use the gemm kernels candle ships. Nothing is linked at
# build time, so the build and the tests never depend on this step.
# Idempotent: a second run checks what is there and does nothing.
set -euo pipefail

VERSION=2026.2.0
WHEEL=mkl-2026.2.0-py2.py3-none-manylinux_2_28_x86_64.whl
SHA256=eaab1875ce9f47ab3c66d5632cef06baf768c05781f2f28847bdbc4343500ed7
# The dispatcher, the core, the sequential threading layer, the LP64 interface and the CPU
# kernels it may pick (AVX-512, AVX2, baseline); the rest of the wheel (MPI, ScaLAPACK, VML,
# other threading layers) is not needed.
LIBS="libmkl_rt.so.3 libmkl_core.so.3 libmkl_sequential.so.3 libmkl_intel_lp64.so.3 libmkl_avx512.so.3 libmkl_avx10.so.3 libmkl_avx2.so.3 libmkl_def.so.3 libmkl_mc3.so.3"

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="$root/.mkl"

if [ -f "$dest/VERSION" ] && [ "$(cat "$dest/VERSION")" = "$VERSION $SHA256" ]; then
  echo "setup_mkl: MKL $VERSION already installed in $dest (nothing to do)"
  exit 0
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
. "$root/scripts/pypi_wheel.sh"
echo "setup_mkl: the mkl wheel is about 220 MB"
fetch_pinned_wheel setup_mkl "mkl==$VERSION" "$WHEEL" "$SHA256" "$tmp"

echo "setup_mkl: unpacking the sequential-layer libraries into $dest/lib"
"$py" - "$tmp/$WHEEL" "$tmp/unpacked" $LIBS <<'PY'
import sys, zipfile
wheel, out, names = sys.argv[1], sys.argv[2], set(sys.argv[3:])
with zipfile.ZipFile(wheel) as z:
    members = [m for m in z.namelist() if m.rsplit("/", 1)[-1] in names]
    z.extractall(out, members)
PY
rm -rf "$dest"
mkdir -p "$dest/lib"
find "$tmp/unpacked" -name 'libmkl_*.so.*' -exec cp {} "$dest/lib/" \;
echo "$VERSION $SHA256" > "$dest/VERSION"
echo "setup_mkl: done: $dest/lib/libmkl_rt.so.3"
