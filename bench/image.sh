#!/usr/bin/env bash
# Radiance RGBE read+write speed against Radiance itself (same file, same output
# encoding, same run), and the peak memory of streaming conversion of a 16384 x 16384
# picture. Needs the conformance
# venv with pyradiance (./test.sh creates it). Prints ratios.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
cargo build --release -q -p candela-cli --bin candela
cargo build --release -q -p candela-image --example rgbe_tool
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
    .venv/bin/python -m pip install -q -r conformance/requirements.txt
fi
RAD=$(.venv/bin/python -c 'import pyradiance,os;print(os.path.dirname(pyradiance.__file__))')/bin
CANDELA=$PWD/target/release/candela
TOOL=$PWD/target/release/examples/rgbe_tool
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"

# The 4096 x 4096 test picture, written by Radiance.
test_picture "$OLDPWD/.venv/bin/python" in.f32
"$RAD/pvalue" -r -df -h -H -y 4096 +x 4096 in.f32 > in.hdr
rm in.f32

# Like for like: the same file in, the same encoding out, on both sides.
#  - RGBE -> RGBE: Radiance's pcompos (reads and writes run-length RGBE scanline by
#    scanline, the least work any Radiance tool does on a picture) against candela
#    convert (streaming) and the library's decode + encode of the whole picture.
#  - RGBE -> XYZE: Radiance's ra_xyze against candela convert to .xyze (streaming).
# Radiance's tools are single-threaded; candela uses every core, so the per-core ratio
# (wall ratio / cores) is printed beside the wall ratio.
THREADS=$(nproc)
t_pcompos=$(best sh -c "'$RAD/pcompos' in.hdr 0 0 > rad.hdr")
t_convert=$(best "$CANDELA" convert in.hdr ours.hdr)
t_ours=$(best "$TOOL" roundtrip in.hdr ours_mem.hdr)
t_raxyze=$(best "$RAD/ra_xyze" in.hdr rad.xyze)
t_xyze=$(best "$CANDELA" convert in.hdr ours.xyze)
cmp_rgbe=$("$RAD/pvalue" -h -H -df ours.hdr | cmp -s - <("$RAD/pvalue" -h -H -df rad.hdr) && echo same || echo DIFFERENT)
echo "RGBE 4096x4096 read + write, best of 3; Radiance 1 thread, candela $THREADS threads:"
echo "  RGBE -> RGBE  Radiance pcompos:                  ${t_pcompos} s"
echo "                candela convert (streaming):       ${t_convert} s"
echo "                candela decode + encode (memory):  ${t_ours} s"
echo "                decoded pixels of the two outputs: $cmp_rgbe"
echo "  RGBE -> XYZE  Radiance ra_xyze:                  ${t_raxyze} s"
echo "                candela convert (streaming):       ${t_xyze} s"
awk -v p="$t_pcompos" -v c="$t_convert" -v m="$t_ours" -v r="$t_raxyze" -v x="$t_xyze" -v n="$THREADS" 'BEGIN {
    printf "  ratio RGBE -> RGBE vs pcompos: streaming %.2fx wall (%.2fx per core), in memory %.2fx wall (%.2fx per core) (target >= 2x wall)\n", p / c, p / c / n, p / m, p / m / n
    printf "  ratio RGBE -> XYZE vs ra_xyze: streaming %.2fx wall (%.2fx per core)\n", r / x, r / x / n }'
[ "$cmp_rgbe" = same ] || { echo "the RGBE outputs differ" >&2; exit 1; }

# Streaming: a 16384 x 16384 picture (1 GiB of pixels as RGBE, 3 GiB as floats).
"$OLDPWD/.venv/bin/python" - <<'PY'
import numpy as np
w, h = 16384, 64
y, x = np.mgrid[0:h, 0:w].astype(np.float32)
np.stack([x / w, y / h, np.full_like(x, 0.25)], -1).astype("<f4").tofile("strip.f32")
PY
"$RAD/pvalue" -r -df -h -H -y 64 +x 16384 strip.f32 > strip.hdr
"$OLDPWD/.venv/bin/python" - <<'PY'
data = open("strip.hdr", "rb").read()
end = data.index(b"\n\n") + 2
end = data.index(b"\n", end) + 1
pixels = data[end:]
with open("big.hdr", "wb") as f:
    f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16384 +X 16384\n")
    for _ in range(16384 // 64):
        f.write(pixels)
PY
rm strip.f32 strip.hdr
/usr/bin/time -v "$CANDELA" convert big.hdr big_out.hdr --stops 1 2> time.log
rss=$(awk -F: '/Maximum resident/ {gsub(/ /, "", $2); print $2}' time.log)
wall=$(awk -F': ' '/Elapsed/ {print $2}' time.log)
echo "streaming convert of 16384x16384 RGBE ($(du -h big.hdr | cut -f1) file): peak RSS $((rss / 1024)) MiB (limit 256 MiB), wall $wall"
[ "$rss" -lt $((256 * 1024)) ] || { echo "peak memory over 256 MiB" >&2; exit 1; }
