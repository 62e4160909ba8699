#!/usr/bin/env bash
# `candela glare` against Radiance's `evalglare -d` (3.06, pyradiance wheel) on three
# 1500 x 1500 fisheye pictures of different character, same file, same settings
# (evalglare's defaults: 2000 cd/m2 threshold, 0.2 rad search, peaks above 50,000 cd/m2),
# both sides writing their full report to a file:
#
#   photo   evalglare's own test photograph (conformance/glare/testimage.hdr, a 182-degree
#           angular fisheye of an office, 786 x 786) resampled to 1500 x 1500 with pfilt
#   sunny   the conformance skylit room under a clear winter sky with the sun in view,
#           rendered by rpict as a 180-degree angular fisheye at 500 x 500 and resampled
#   night   scenes/night.rad (three bare bulbs in a dark room), hemispherical, same way
#
# Prints both times, the ratio, the threads each side used (evalglare has one; the per-core
# ratio is the ratio over candela's thread count) and whether the two agree (DGP, UGR,
# source count). The worst ratio is the headline. Best of BENCH_RUNS (3) interleaved runs.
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

pfilt -1 -x 1500 -y 1500 -pa 0 "$CONF/glare/testimage.hdr" > photo.hdr
mgf2rad "$CONF/render_scenes/skylit_room.mgf" > room.rad
{
    gensky 12 21 12 +s -a 52 -o -4.4 -m -15
    echo "skyfunc glow sky_glow 0 0 4 .9 .9 1.15 0"
    echo "sky_glow source sky 0 0 4 0 0 1 180"
    echo "skyfunc glow ground_glow 0 0 4 1.4 .9 .6 0"
    echo "ground_glow source ground 0 0 4 0 0 -1 180"
} > sky.rad
oconv sky.rad room.rad > room.oct
RP=(-x 500 -y 500 -ab 1 -ad 256 -as 64 -aa .15 -ar 64)
rpict "${RP[@]}" -vta -vp 1.5 3.0 1.2 -vd 0 -1 0 -vu 0 0 1 -vh 180 -vv 180 room.oct > small.hdr
pfilt -1 -x 1500 -y 1500 -pa 0 small.hdr > sunny.hdr
oconv "$CONF/scenes/night.rad" > night.oct
rpict "${RP[@]}" -vth -vp 3 .5 1.5 -vd 0 1 0 -vu 0 0 1 -vh 180 -vv 180 night.oct > small.hdr
pfilt -1 -x 1500 -y 1500 -pa 0 small.hdr > night.hdr

"$PY" - "$CANDELA" "${BENCH_RUNS:-3}" "$LOAD" <<'PY'
import json, os, subprocess, sys, time
from datetime import datetime, timezone

candela, runs, load = sys.argv[1], int(sys.argv[2]), sys.argv[3]
threads = int(os.environ.get("RAYON_NUM_THREADS") or len(os.sched_getaffinity(0)))
names = ["photo", "sunny", "night"]

def timed(cmd, out):
    with open(out, "wb") as f:
        t = time.perf_counter()
        subprocess.run(cmd, stdout=f, stderr=subprocess.DEVNULL, check=True)
        return time.perf_counter() - t

best = {n: {"evalglare": float("inf"), "candela": float("inf")} for n in names}
for _ in range(runs):
    for n in names:
        best[n]["evalglare"] = min(best[n]["evalglare"], timed(["evalglare", "-d", f"{n}.hdr"], f"{n}_eg.txt"))
        best[n]["candela"] = min(best[n]["candela"], timed(
            [candela, "glare", "--json", f"{n}.json", f"{n}.hdr"], f"{n}_candela.txt"))

def agreement(n):
    lines = open(f"{n}_eg.txt").read().strip().splitlines()
    keys, values = lines[-1].split(":", 1)
    eg = dict(zip(keys.split(","), map(float, values.split())))
    count = int(next(l for l in lines if "No pixels" in l).split()[0])
    ours = json.load(open(f"{n}.json"))[0]
    i = ours["indices"]
    return (f"DGP {eg['dgp']:.3f}/{i['dgp']:.3f}, UGR {eg['ugr']:.2f}/{i['ugr']:.2f}, "
            f"sources {count}/{len(ours['sources'])}")

cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "unknown CPU")
print(f"glare, 1500 x 1500 fisheyes, evalglare -d vs candela glare --json, best of {runs} interleaved runs")
print(f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {cpu}, {os.cpu_count()} cpus, load average {load} before the run")
print(f"threads: evalglare 1, candela {threads}; per core = ratio / {threads}")
print()
print(f"{'input':7} {'evalglare':>10} {'candela':>9} {'ratio':>7} {'per core':>8}  agreement (evalglare/candela)")
worst = None
for n in names:
    t = best[n]
    r = t["evalglare"] / t["candela"]
    worst = r if worst is None else min(worst, r)
    print(f"{n:7} {t['evalglare']:>8.3f} s {t['candela']:>7.3f} s {r:>6.1f}x {r / threads:>7.1f}x  {agreement(n)}")
print()
print(f"headline (worst input): candela glare {worst:.1f}x evalglare wall, {worst / threads:.1f}x per core")
PY
