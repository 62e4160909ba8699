#!/usr/bin/env bash
# Histogram adjustment with all human effects on four 4096 x 2048 pictures of different
# character: `candela tonemap -h` against Radiance's `pcond -h` on the same file in the
# same run, like for like: both read the .hdr and write display-linear RGBE for sRGB
# primaries (`pcond -p` with the sRGB chromaticities; candela's default display), each
# to a file in the same folder. candela runs twice, with pcond's constants
# (`--constants radiance`, the mode checked against pcond) and with the paper's (the
# default). Runs are interleaved and the best wall time of BENCH_RUNS (5) is kept.
#
#   office  the sunlit office of the conformance suite, rendered at 1024 x 512 over a 2:1
#           view and resampled (a window, sunlit patches, dark corners)
#   night   the street under dim lamps, rendered the same way: nearly every pixel is
#           mesopic (0.001-3 cd/m2), so colour loss and acuity loss act everywhere
#   photo   a real HDR photograph, bench/inputs/moonless_golf_1k.hdr (a night sky over a
#           golf course, see bench/inputs/SOURCES.md), as a 4 x 4 mosaic with pcompos
#   neon    bench/inputs/neon.rad: saturated coloured tubes in a dark hall, rendered and
#           taken as Rec. 2020 RGB, so that many colours lie outside the sRGB gamut
#
# Prints per picture both times, the ratio, the threads each side used (pcond has one;
# the per-core ratio is the ratio over candela's thread count), what was applied, and
# how far candela's radiance-mode output is from pcond's (8-bit sRGB codes).
# Needs the conformance venv with pyradiance (./test.sh creates it). CANDELA_BIN=path
# times a prebuilt binary instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
bench_env
SCENES=$PWD/conformance/scenes
INPUTS=$PWD/bench/inputs
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
LOAD=$(cut -d' ' -f1-3 /proc/loadavg)

RENDER=(-x 1024 -y 512 -pa 0 -ab 1 -ad 256 -aa .2 -ar 32 -ps 2 -dj .5)
WIDE=(-vtv -vd 0 1 -.05 -vu 0 0 1 -vh 90 -vv 55)
# render SCENE.rad OUT.hdr VIEW...: 1024 x 512, then resampled to 4096 x 2048.
render() {
    local scene=$1 out=$2
    shift 2
    oconv "$scene" > scene.oct
    rpict "$@" "${RENDER[@]}" scene.oct > small.hdr 2>/dev/null
    pfilt -1 -x 4096 -y 2048 -pa 0 small.hdr > "$out"
}
cp "$SCENES"/office.rad "$SCENES"/street.rad "$INPUTS"/neon.rad .
render office.rad office.hdr "${WIDE[@]}" -vp 2 .6 1.5
render street.rad night.hdr "${WIDE[@]}" -vp 0 0 1.7
tiles=()
for y in 0 512 1024 1536; do
    for x in 0 1024 2048 3072; do tiles+=("$INPUTS/moonless_golf_1k.hdr" "$x" "$y"); done
done
pcompos -x 4096 -y 2048 "${tiles[@]}" > photo.hdr
RENDER=(-x 1024 -y 512 -pa 0 -ab 1 -ad 128 -as 32 -aa .25 -ar 16 -ps 2 -dj .5)
render neon.rad neon_srgb.hdr -vf "$INPUTS"/neon.vf
getinfo -a "PRIMARIES= 0.708 0.292 0.170 0.797 0.131 0.046 0.3127 0.3290" \
    < neon_srgb.hdr > neon.hdr

"$PY" - "$CANDELA" "${BENCH_RUNS:-5}" "$LOAD" <<'PY'
import os, re, subprocess, sys, time
from datetime import datetime, timezone
import numpy as np

candela, runs, load = sys.argv[1], int(sys.argv[2]), sys.argv[3]
srgb = "0.64 0.33 0.30 0.60 0.15 0.06 0.3127 0.3290".split()
threads = int(os.environ.get("RAYON_NUM_THREADS") or len(os.sched_getaffinity(0)))
inputs = ["office", "night", "photo", "neon"]

def sides(name):
    return {
        "pcond": (["pcond", "-h", "-p", *srgb, f"{name}.hdr"], f"{name}_pcond.hdr"),
        "radiance": ([candela, "tonemap", f"{name}.hdr", f"{name}_rad.hdr", "-h",
                      "--constants", "radiance"], None),
        "paper": ([candela, "tonemap", f"{name}.hdr", f"{name}_paper.hdr", "-h"], None),
    }

def run(cmd, stdout):
    with open(stdout, "wb") if stdout else open(os.devnull, "wb") as out:
        t = time.perf_counter()
        subprocess.run(cmd, stdout=out, stderr=subprocess.DEVNULL, check=True)
        return time.perf_counter() - t

def codes(path):
    h, w = (int(v) for v in subprocess.run(["getinfo", "-d", path], capture_output=True,
            text=True, check=True).stdout.split()[-3::2])
    raw = subprocess.run(["pvalue", "-h", "-H", "-df", path], capture_output=True,
                         check=True).stdout
    v = np.clip(np.frombuffer(raw, np.float32).reshape(h, w, 3), 0, 1).astype(np.float64)
    e = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.round(e * 255)

def info(name):
    err = subprocess.run([candela, "tonemap", f"{name}.hdr", "verbose.hdr", "-h",
                          "--constants", "radiance", "--verbose"], capture_output=True,
                         text=True).stderr
    fov = re.search(r"foveal image (\d+x\d+)", err).group(1)
    steps = re.search(r"veil (\w+), acuity (\w+), colour (\w+)", err).groups()
    on = [n for n, s in zip(["veil", "acuity", "colour"], steps) if s == "on"]
    mapping = "linear" if "linear mapping" in err else "histogram"
    gamut = subprocess.run([candela, "info", f"{name}.hdr"], capture_output=True,
                           text=True).stdout
    out = re.search(r"out of sRGB\s+([\d.]+) %", gamut).group(1)
    return f"foveal {fov}, {'+'.join(on) or 'none'}, {mapping} map, {out} % out of sRGB"

best = {}
for name in inputs:
    cmds = sides(name)
    t = {k: float("inf") for k in cmds}
    for _ in range(runs):
        for k, (cmd, out) in cmds.items():
            t[k] = min(t[k], run(cmd, out))
    best[name] = t

cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
            if l.startswith("model name")), "unknown CPU")
print(f"tonemap -h, 4096 x 2048, RGBE out on both sides, best of {runs} interleaved runs")
print(f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {cpu}, {os.cpu_count()} cpus, "
      f"load average {load} before the run")
print(f"threads: pcond 1, candela {threads}; per core = ratio / {threads}")
print()
head = ("input", "pcond -h", "radiance", "ratio", "per core", "paper", "ratio", "per core",
        "MAE/P99 codes")
print("{:7} {:>9} {:>9} {:>6} {:>8} {:>9} {:>6} {:>8}  {}".format(*head))
worst = {}
for name in inputs:
    t = best[name]
    ref = codes(f"{name}_pcond.hdr")
    d = np.abs(codes(f"{name}_rad.hdr") - ref)
    row = [name, f"{t['pcond']:.3f} s"]
    for mode in ["radiance", "paper"]:
        r = t["pcond"] / t[mode]
        worst[mode] = min(worst.get(mode, (r, name)), (r, name))
        row += [f"{t[mode]:.3f} s", f"{r:.1f}x", f"{r / threads:.1f}x"]
    row.append(f"{d.mean():.2f}/{np.percentile(d, 99):.0f}")
    print("{:7} {:>9} {:>9} {:>6} {:>8} {:>9} {:>6} {:>8}  {}".format(*row))
print()
for name in inputs:
    print(f"  {name}: {info(name)}")
print()
for mode in ["radiance", "paper"]:
    r, name = worst[mode]
    print(f"worst, --constants {mode}: {r:.1f}x wall ({r / threads:.1f}x per core) "
          f"on {name}; target >= 5x: {'met' if r >= 5 else 'NOT met'}")
PY
