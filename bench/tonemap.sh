#!/usr/bin/env bash
# Histogram adjustment with all human effects on a 4096 x 2048 picture: `candela
# tonemap -h` against Radiance's `pcond -h` on the same file in the same run (both
# read the .hdr and write their result; pcond's output is the display-linear RGBE it
# always writes, ours an 8-bit PNG, the target line, and, separately timed, the same
# RGBE output as pcond's, with the paper's constants and with pcond's own, whose two
# serial random-pixel draws cost about 0.08 s each).
# Needs the conformance venv with pyradiance (./test.sh creates it). Prints ratios.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
cargo build --release -q -p candela-cli --bin candela
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
    .venv/bin/python -m pip install -q -r conformance/requirements.txt
fi
RAD=$(.venv/bin/python -c 'import pyradiance,os;print(os.path.dirname(pyradiance.__file__))')/bin
export PATH="$RAD:$PATH" RAYPATH="$RAD/../lib"
CANDELA=${CARGO_TARGET_DIR:-$PWD/target}/release/candela
SCENES=$PWD/conformance/scenes
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"

# The sunlit office of the conformance suite, rendered at 1024 x 512 over a 2:1 view
# and resampled to 4096 x 2048 (a wide picture with a window and sunlit patches).
cp "$SCENES"/office.rad .
oconv office.rad > office.oct
rpict -vtv -vp 2 .6 1.5 -vd 0 1 -.05 -vu 0 0 1 -vh 90 -vv 55 -x 1024 -y 512 -pa 0 \
    -ab 1 -ad 256 -aa .2 -ar 32 -ps 2 -dj .5 office.oct > small.hdr 2>/dev/null
pfilt -1 -x 4096 -y 2048 -pa 0 small.hdr > wide.hdr
getinfo -d wide.hdr

t_pcond=$(best sh -c "pcond -h wide.hdr > pcond.hdr")
t_png=$(best "$CANDELA" tonemap wide.hdr ours.png -h)
t_hdr=$(best "$CANDELA" tonemap wide.hdr ours.hdr -h)
t_rad=$(best "$CANDELA" tonemap wide.hdr ours_rad.hdr -h --constants radiance)
echo "tonemap -h, 4096x2048 ($(nproc) cpus), best of 3:"
echo "  Radiance pcond -h (RGBE out):                     ${t_pcond} s"
echo "  candela tonemap -h (PNG out):                     ${t_png} s"
echo "  candela tonemap -h (RGBE out, as pcond):          ${t_hdr} s"
echo "  candela tonemap -h --constants radiance (RGBE):   ${t_rad} s"
awk -v a="$t_pcond" -v b="$t_png" -v c="$t_hdr" -v d="$t_rad" 'BEGIN {
    printf "  ratio vs pcond: %.1fx (PNG; target >= 5x), %.1fx (RGBE), %.1fx (RGBE, pcond constants)\n", a / b, a / c, a / d }'
