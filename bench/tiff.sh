#!/usr/bin/env bash
# LogLuv TIFF encode/decode speed against libtiff's tiffcp on the same 4096 x 4096 picture
# (same run). Needs libtiff-tools (tiffcp) and the conformance venv (./test.sh sets both up).
# Prints the ratios (above 1: candela is faster).
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
command -v tiffcp >/dev/null || { echo "bench/tiff.sh: tiffcp not found (apt-get install libtiff-tools)" >&2; exit 1; }
cargo build --release -q -p candela-cli --bin candela
CANDELA=$PWD/target/release/candela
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
t_lib_enc=$(best tiffcp -c sgilog luv48.tif lib32.tif)
t_lib_dec=$(best tiffcp -c none logluv32.tif lib48.tif)
t_our_enc=$(best "$CANDELA" convert luv48.tif ours32.tif --compression logluv)
t_our_dec=$(best "$CANDELA" convert logluv32.tif ours_float.tif --compression float)
echo "LogLuv 4096x4096 ($(nproc) cpus), best of 3:"
echo "  libtiff tiffcp -c sgilog (encode):           ${t_lib_enc} s"
echo "  libtiff tiffcp -c none of SGILOG (decode):   ${t_lib_dec} s"
echo "  candela convert LogLuv48 -> LogLuv32:        ${t_our_enc} s"
echo "  candela convert LogLuv32 -> float TIFF:      ${t_our_dec} s"
awk -v a="$t_lib_enc" -v b="$t_our_enc" -v c="$t_lib_dec" -v d="$t_our_dec" 'BEGIN {
    printf "  ratio encode %.2fx, decode %.2fx (target >= 1x)\n", a / b, c / d }'
echo "  (tiffcp re-codes LogLuv integers; candela decodes to float XYZ and encodes from it)"
