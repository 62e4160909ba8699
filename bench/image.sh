#!/usr/bin/env bash
# Radiance RGBE read+write speed against Radiance itself (same file, same run), and the
# peak memory of streaming conversion of a 16384 x 16384 picture. Needs the conformance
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

t_raxyze=$(best "$RAD/ra_xyze" in.hdr rad.xyze)
t_pvalue=$(best sh -c "'$RAD/pvalue' -h -H -df in.hdr | '$RAD/pvalue' -r -df -h -H -y 4096 +x 4096 > rt.hdr")
t_ours=$(best "$TOOL" roundtrip in.hdr ours.hdr)
t_convert=$(best "$CANDELA" convert in.hdr ours.xyze)
echo "RGBE 4096x4096 read + write ($(nproc) cpus), best of 3:"
echo "  Radiance ra_xyze RGBE -> XYZE:             ${t_raxyze} s"
echo "  Radiance pvalue -df | pvalue -r round trip: ${t_pvalue} s"
echo "  candela decode + encode (in memory):        ${t_ours} s"
echo "  candela convert RGBE -> XYZE (streaming):   ${t_convert} s"
awk -v a="$t_raxyze" -v b="$t_ours" -v c="$t_convert" -v p="$t_pvalue" 'BEGIN {
    printf "  ratio vs ra_xyze: in memory %.2fx, streaming convert %.2fx (target >= 2x)\n", a / b, a / c
    printf "  ratio vs pvalue round trip: %.1fx\n", p / b }'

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
