#!/usr/bin/env bash
# Camera calibration from a chart: `candela calibrate chart` against Radiance's
# `macbethcal` on the same 24 MP (6000 x 4000) synthetic chart photograph in the same run.
# The chart fills most of the frame in perspective (patches about 700 px wide), seen by
# a simulated camera (3 x 3 channel mixing, a power-law response per channel, 1 %
# Gaussian noise per pixel), written as RGBE. Both sides fit and write a check picture:
#
#   candela   calibrate chart chart.hdr --corners ... -o candela.cal --check check.png
#   macbethcal -d debug.hdr -p ... chart.hdr macbeth.cal
#
# Each wall time includes reading the 24 MP picture (for both, most of the work). Runs
# are interleaved; the best wall time of BENCH_RUNS (5) is kept. Prints both times, the
# ratio, the threads each side used (macbethcal has one; the per-core ratio is the ratio
# over candela's thread count) and the two fits' mean CIEDE2000 on the chart as candela
# reports them.
# Needs the conformance venv with pyradiance (./test.sh creates it). CANDELA_BIN=path
# times a prebuilt binary instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
bench_env
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
LOAD=$(cut -d' ' -f1-3 /proc/loadavg)

"$PY" - "$CANDELA" "${BENCH_RUNS:-5}" "$LOAD" <<'PY'
import os, re, subprocess, sys, time
from datetime import datetime, timezone
import numpy as np

candela, runs, load = sys.argv[1], int(sys.argv[2]), sys.argv[3]
threads = int(os.environ.get("RAYON_NUM_THREADS") or len(os.sched_getaffinity(0)))
W, H = 6000, 4000
# ColorChecker sRGB codes (2005 values), linearised: plausible scene colours.
codes = np.array([
    [115, 82, 68], [194, 150, 130], [98, 122, 157], [87, 108, 67], [133, 128, 177],
    [103, 189, 170], [214, 126, 44], [80, 91, 166], [193, 90, 99], [94, 60, 108],
    [157, 188, 64], [224, 163, 46], [56, 61, 150], [70, 148, 73], [175, 54, 60],
    [231, 199, 31], [187, 86, 149], [8, 133, 161], [243, 243, 242], [200, 200, 200],
    [160, 160, 160], [122, 122, 121], [85, 85, 85], [52, 52, 52]]) / 255.0
refs = np.where(codes <= 0.04045, codes / 12.92, ((codes + 0.055) / 1.055) ** 2.4)
mix = np.array([[0.82, 0.14, 0.04], [0.08, 0.84, 0.08], [0.03, 0.17, 0.80]])
gamma = np.array([1.08, 1.0, 0.93])
quad = [(500, 300), (5600, 450), (5450, 3700), (650, 3550)]  # ul ur lr ll, y down

def homography(src, dst):
    a, b = [], []
    for (s, t), (x, y) in zip(src, dst):
        a += [[s, t, 1, 0, 0, 0, -s * x, -t * x], [0, 0, 0, s, t, 1, -s * y, -t * y]]
        b += [x, y]
    return np.append(np.linalg.solve(np.array(a, float), np.array(b, float)), 1).reshape(3, 3)

inv = np.linalg.inv(homography([(0, 0), (1, 0), (1, 1), (0, 1)], quad))
rng = np.random.default_rng(3)
img = np.empty((H, W, 3), np.float32)
for y0 in range(0, H, 500):  # in bands, to keep memory low
    yy, xx = np.mgrid[y0:y0 + 500, 0:W]
    p = np.stack([xx + 0.5, yy + 0.5, np.ones_like(xx)], -1).astype(float) @ inv.T
    s, t = p[..., 0] / p[..., 2] * 6, p[..., 1] / p[..., 2] * 4
    scene = np.full(s.shape + (3,), 0.2)
    inside = (s >= 0) & (s < 6) & (t >= 0) & (t < 4)
    col, row = np.clip(s.astype(int), 0, 5), np.clip(t.astype(int), 0, 3)
    fu, fv = s - col, t - row
    patch = inside & (fu > 0.1) & (fu < 0.9) & (fv > 0.1) & (fv < 0.9)
    scene[inside] = 0.02
    scene[patch] = refs[(row * 6 + col)[patch]]
    raw = 0.75 * np.power(np.clip(scene @ mix.T, 0, None), gamma)
    img[y0:y0 + 500] = raw * (1 + 0.01 * rng.standard_normal(raw.shape))
with open("chart.pfm", "wb") as f:  # PFM rows run bottom to top
    f.write(f"PF\n{W} {H}\n-1.0\n".encode())
    f.write(np.ascontiguousarray(img[::-1]).astype("<f4").tobytes())
del img
subprocess.run([candela, "convert", "chart.pfm", "chart.hdr"], check=True)
os.remove("chart.pfm")
ul, ur, lr, ll = quad
corners = [v for x, y in (ul, ur, ll, lr) for v in (x, H - 1 - y)]

sides = {
    "candela": [candela, "calibrate", "chart", "chart.hdr", "--corners",
                ",".join(map(str, corners)), "-o", "candela.cal", "--json", "candela.json",
                "--check", "check.png"],
    "macbethcal": ["macbethcal", "-d", "debug.hdr", "-p", *map(str, corners), "chart.hdr",
                   "macbeth.cal"],
}

def run(cmd):
    t = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t

best = {k: float("inf") for k in sides}
for _ in range(runs):
    for k, cmd in sides.items():
        best[k] = min(best[k], run(cmd))
err = subprocess.run(sides["candela"], capture_output=True, text=True).stderr
fit = re.search(r"mean CIEDE2000 .*", err)
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
            if l.startswith("model name")), "unknown CPU")
r = best["macbethcal"] / best["candela"]
print(f"calibrate chart, {W} x {H} RGBE chart photograph, fit + check picture, "
      f"best of {runs} interleaved runs")
print(f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {cpu}, {os.cpu_count()} cpus, "
      f"load average {load} before the run")
print(f"threads: macbethcal 1, candela {threads}; per core = ratio / {threads}")
print(f"  macbethcal -d -p:                {best['macbethcal']:.3f} s")
print(f"  candela calibrate chart --check: {best['candela']:.3f} s")
print(f"  ratio (macbethcal / candela) {r:.2f}, per core {r / threads:.2f}")
print(f"  candela: {fit.group(0) if fit else err.strip()}")
PY
