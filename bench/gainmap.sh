#!/usr/bin/env bash
# Gain-map JPEG encode and decode of a 12 MP picture (4000 x 3000): `candela convert
# IN.pfm OUT.jpg --gain-map` (histogram-adjusted SDR base, 3-channel full-size map,
# quality 95) and `candela convert OUT.jpg HDR.pfm` (full headroom) against libultrahdr
# through imagecodecs (`ultrahdr_encode` of the same picture as float16, `ultrahdr_decode`
# to float16) in the same run. Best wall time of BENCH_RUNS (3) each; candela's times are
# whole command runs (reading the 144 MB PFM, or writing it, included), libultrahdr's are
# the calls alone inside Python. Prints both times and the ratio, encode and decode
# separately. CANDELA_BIN=path times a prebuilt binary instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
bench_env
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
RUNS=${BENCH_RUNS:-3}
"$PY" - "$WORK" "$CANDELA" "$RUNS" <<'PY'
import subprocess, sys, time
from pathlib import Path
import numpy as np
import imagecodecs

work, candela, runs = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
w, h = 4000, 3000
rng = np.random.default_rng(7)
y, x = np.mgrid[0:h, 0:w].astype(np.float32)
# A daylit scene in SDR-white units: a bright window, a gradient room, texture.
img = np.stack([0.05 + 2 * x / w, 0.04 + 1.5 * y / h, np.full_like(x, 0.3)], -1)
img[: h // 3, w // 2:] += 30.0
img *= rng.uniform(0.8, 1.25, (h, w, 1)).astype(np.float32)
pfm = work / "in.pfm"
with open(pfm, "wb") as f:
    f.write(b"PF\n%d %d\n-1.0\n" % (w, h))
    # PFM holds values; 203/179 makes 1.0 here the 203 cd/m2 SDR white of the gain map.
    (img[::-1] * (203 / 179)).astype("<f4").tofile(f)
rgba = np.ones((h, w, 4), np.float16)
rgba[..., :3] = img

def best(fn):
    t = 1e9
    for _ in range(runs):
        s = time.perf_counter(); fn(); t = min(t, time.perf_counter() - s)
    return t

jpg, out = work / "gm.jpg", work / "out.pfm"
c_enc = best(lambda: subprocess.run([candela, "convert", str(pfm), str(jpg), "--gain-map"], check=True))
u_enc = best(lambda: imagecodecs.ultrahdr_encode(rgba))
c_dec = best(lambda: subprocess.run([candela, "convert", str(jpg), str(out)], check=True))
data = imagecodecs.ultrahdr_encode(rgba)
u_dec = best(lambda: imagecodecs.ultrahdr_decode(data))
print(f"gain-map JPEG, {w} x {h} ({w * h / 1e6:.0f} MP), best of {runs}")
print(f"  encode  candela {c_enc:7.3f} s   libultrahdr {u_enc:7.3f} s   ratio candela/libultrahdr {c_enc / u_enc:5.2f}")
print(f"  decode  candela {c_dec:7.3f} s   libultrahdr {u_dec:7.3f} s   ratio candela/libultrahdr {c_dec / u_dec:5.2f}")
print(f"  sizes   candela {jpg.stat().st_size / 1e6:.2f} MB   libultrahdr {len(data) / 1e6:.2f} MB")
PY
