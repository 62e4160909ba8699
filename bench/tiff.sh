#!/usr/bin/env bash
# LogLuv TIFF encode/decode speed against libtiff's tiffcp on the same 4096 x 4096 picture
# (same run). Needs libtiff-tools (tiffcp) and the conformance venv (./test.sh sets both up).
# Prints the ratios (above 1: candela is faster).
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
command -v tiffcp >/dev/null || { echo "bench/tiff.sh: tiffcp not found (apt-get install libtiff-tools)" >&2; exit 1; }
cargo build --release -q -p candela-cli --bin candela
cargo build --release -q -p candela-image --example tiff_roundtrip
CANDELA=${CARGO_TARGET_DIR:-$PWD/target}/release/candela
TOOL=${CARGO_TARGET_DIR:-$PWD/target}/release/examples/tiff_roundtrip
PY=$PWD/.venv/bin/python
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
test_picture "$PY" in.f32
"$PY" -c '
import numpy as np
img = np.fromfile("in.f32", "<f4").reshape(4096, 4096, 3)
with open("in.pfm", "wb") as f:
    f.write(b"PF\n4096 4096\n-1.0\n")
    f.write(np.ascontiguousarray(img[::-1]).tobytes())
'
"$CANDELA" convert in.pfm logluv32.tif                 # SGILOG (32-bit LogLuv)
tiffcp -c none logluv32.tif luv48.tif                  # libtiff: uncompressed LogLuv

# The same work on both sides: a 32-bit LogLuv file decoded to float XYZ in memory, and
# those floats encoded back to a 32-bit LogLuv file (file reading and writing included).
# libtiff runs in-process through ctypes (SGILOGDATAFMT_FLOAT, no dithering); best of 3
# for each step.
best_step() { # best_step STEP CMD...: the smallest value of STEP over three JSON runs
    local step=$1; shift
    for _ in 1 2 3; do "$@"; done | "$PY" -c "
import json, sys
print(min(json.loads(l)['$step'] for l in sys.stdin))"
}
t_lib_dec=$(best_step decode "$PY" "$OLDPWD/bench/tiff_libtiff.py" logluv32.tif lib32.tif)
t_lib_enc=$(best_step encode "$PY" "$OLDPWD/bench/tiff_libtiff.py" logluv32.tif lib32.tif)
t_our_dec=$(best_step decode "$TOOL" time logluv32.tif ours32.tif)
t_our_enc=$(best_step encode "$TOOL" time logluv32.tif ours32.tif)
echo "LogLuv 32-bit 4096x4096 ($(nproc) cpus), best of 3:"
echo "  libtiff decode to float XYZ (SGILOGDATAFMT_FLOAT):  ${t_lib_dec} s"
echo "  candela decode to float XYZ:                        ${t_our_dec} s"
echo "  libtiff encode float XYZ (SGILOG, no dithering):    ${t_lib_enc} s"
echo "  candela encode float XYZ:                           ${t_our_enc} s"
awk -v a="$t_lib_enc" -v b="$t_our_enc" -v c="$t_lib_dec" -v d="$t_our_dec" 'BEGIN {
    printf "  ratio encode %.2fx, decode %.2fx (target >= 1x)\n", a / b, c / d }'

# The command-line tools, for reference (not the same work: tiffcp re-codes LogLuv
# integers, candela convert goes through floats and writes a whole TIFF).
t_cp_enc=$(best tiffcp -c sgilog luv48.tif lib32.tif)
t_cp_dec=$(best tiffcp -c none logluv32.tif lib48.tif)
t_cv_enc=$(best "$CANDELA" convert luv48.tif ours32.tif --compression logluv)
echo "  tiffcp -c sgilog LogLuv48 -> LogLuv32: ${t_cp_enc} s; tiffcp -c none LogLuv32 -> 48: ${t_cp_dec} s"
echo "  candela convert LogLuv48 -> LogLuv32:  ${t_cv_enc} s"
