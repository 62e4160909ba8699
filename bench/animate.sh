#!/usr/bin/env bash
# `candela animate` with key frames every 4th frame against rendering every frame (the same
# command with --key-every 1), on a 24-frame walk through the demo office at 160 x 115 pixels
# and 64 samples per pixel, same machine, same run. Prints both times, the ratio, and the
# worst median 8x8-block difference of an interpolated frame from its rendered twin.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
bench_env
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
SCENE=$PWD/crates/candela-cli/src/demo_scene/office.mgf
"$PY" -c "
for k in range(24):
    print(f'-vtv -vp {2.0 + 0.02 * k:.3f} {0.6 + 0.04 * k:.3f} 1.5 -vd 0 1 -0.05 -vu 0 0 1 -vh 60 -vv 45')" > "$WORK/walk.txt"
t0=$(date +%s.%N)
"$CANDELA" animate "$SCENE" "$WORK/walk.txt" -o "$WORK/keys/f%04d.pfm" --key-every 4 --spp 64 -x 160 -y 120 2>/dev/null
t1=$(date +%s.%N)
"$CANDELA" animate "$SCENE" "$WORK/walk.txt" -o "$WORK/all/f%04d.pfm" --key-every 1 --spp 64 -x 160 -y 120 2>/dev/null
t2=$(date +%s.%N)
"$PY" - "$WORK" "$t0" "$t1" "$t2" <<'PY'
import sys
from pathlib import Path
import numpy as np
work, t0, t1, t2 = Path(sys.argv[1]), *map(float, sys.argv[2:])
def read(p):
    b = p.read_bytes().split(b"\n", 3)
    w, h = map(int, b[1].split())
    a = np.frombuffer(b[3], "<f4").reshape(h, w, 3)[::-1].astype(float) @ np.array([0.2126, 0.7152, 0.0722])
    h8, w8 = h // 8 * 8, w // 8 * 8
    return a[:h8, :w8].reshape(h8 // 8, 8, w8 // 8, 8).mean((1, 3))
worst = 0.0
for k in range(24):
    if k % 4 == 0 or k == 23:
        continue
    a, b = read(work / "keys" / f"f{k:04d}.pfm"), read(work / "all" / f"f{k:04d}.pfm")
    ok = b > 1e-4
    worst = max(worst, float(np.median(np.abs(a[ok] - b[ok]) / b[ok])))
keyed, full = t1 - t0, t2 - t1
print("animate, 24 frames of the demo office, 160 x 115, 64 spp")
print(f"every frame rendered: {full:.1f} s; key frames every 4th (7 keys): {keyed:.1f} s; ratio {full / keyed:.2f}x")
print(f"worst median 8x8-block difference of an interpolated frame: {100 * worst:.2f} %")
PY
