#!/usr/bin/env bash
# Annual daylight for 1000 sensors x 8760 hours: `candela daylight` against Radiance's
# two-phase pipeline on the same machine, same scene, same sky subdivision (Tregenza, MF 1)
# and bounces (-ab 3): rfluxmtx -I+ (with -n equal to the cores) + epw2wea + gendaymtx +
# dctimestep + rmtxop to lux, against candela reading the same .wea, tracing the
# coefficients and writing the hourly illuminance as binary floats. Both sides also
# compute the matrix product for every hour; candela's time includes the metrics, the
# direct-sun pass for ASE and its files.
#
# Accuracy is measured, not assumed: each side runs twice (rfluxmtx at -ad N and N/2,
# candela with two seeds) and the per-sensor RMS relative difference of the hourly values
# over daylit hours gives each side's noise (1 sigma of the full run). The scene is the
# conformance skylit room (3 x 4 m, a glazed south window) with a 25 x 40 grid.
#
# Prints both times, the ratio, the per-core ratio and both noises. BENCH_AD (16384) sets
# rfluxmtx's -ad, BENCH_PATHS (16384) candela's --paths. Needs the conformance venv.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
bench_env
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
CORES=$(nproc)
AD=${BENCH_AD:-16384}
PATHS=${BENCH_PATHS:-16384}
LOAD=$(cut -d' ' -f1-3 /proc/loadavg)

mgf2rad "$CONF/render_scenes/skylit_room.mgf" > room.rad
oconv room.rad > room.oct
"$PY" -c "
for i in range(25):
    for j in range(40):
        print(0.06 + 0.12 * i, 0.05 + 0.1 * j, 0.75, 0, 0, 1)" > grid.pts
cat > sky.rad <<'RAD'
#@rfluxmtx h=u u=Y
void glow ground_glow 0 0 4 1 1 1 0
ground_glow source ground 0 0 4 0 0 -1 180
#@rfluxmtx h=r1 u=Y
void glow sky_glow 0 0 4 1 1 1 0
sky_glow source sky 0 0 4 0 0 1 180
RAD
EPW=$(ls "$CONF"/weather/*.epw | head -1)

radiance() {  # radiance AD OUT: the whole two-phase pipeline
    epw2wea "$EPW" site.wea
    gendaymtx -m 1 site.wea > sky.mtx 2>/dev/null
    rfluxmtx -n "$CORES" -I+ -y 1000 -ab 3 -ad "$1" -lw 1e-5 - sky.rad -i room.oct < grid.pts > dc.mtx 2>/dev/null
    dctimestep dc.mtx sky.mtx | rmtxop -ff -c 47.4 119.9 11.6 - > "$2"
}
candela() {  # candela SEED OUT
    "$CANDELA" daylight "$CONF/render_scenes/skylit_room.mgf" --weather site.wea --points grid.pts \
        --bounces 3 --paths "$PATHS" --seed "$1" --space radiance --hourly binary -o "$2" 2>/dev/null
}
epw2wea "$EPW" site.wea
t0=$(date +%s.%N); radiance "$AD" rad.mtx; t1=$(date +%s.%N)
candela 1 ours; t2=$(date +%s.%N)
radiance $((AD / 2)) rad_half.mtx
candela 2 ours2

"$PY" - "$t0" "$t1" "$t2" "$CORES" "$AD" "$PATHS" "$LOAD" <<'PY'
import json, sys
from datetime import datetime, timezone
import numpy as np

t0, t1, t2 = map(float, sys.argv[1:4])
cores, ad, paths, load = int(sys.argv[4]), sys.argv[5], sys.argv[6], sys.argv[7]

def rad(path):
    raw = open(path, "rb").read()
    body = raw.split(b"\n\n", 1)[1]
    return np.frombuffer(body, dtype="<f4").reshape(1000, -1).astype(np.float64)

def ours(folder):
    shape = json.load(open(f"{folder}/hourly.json"))
    v = np.fromfile(f"{folder}/hourly.f32", dtype="<f4").astype(np.float64)
    return v.reshape(shape["sensors"], shape["steps"])

r, rh, o, o2 = rad("rad.mtx"), rad("rad_half.mtx"), ours("ours"), ours("ours2")
day = r.max(axis=0) > 1
def rel(a, b):
    return np.abs(a[:, day] - b[:, day]) / np.maximum(b[:, day], 10)
noise_r = np.sqrt(np.mean(rel(rh, r) ** 2, axis=1)) / np.sqrt(3)
noise_o = np.sqrt(np.mean(rel(o2, o) ** 2, axis=1)) / np.sqrt(2)
tr, to = t1 - t0, t2 - t1
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(f"daylight, 1000 sensors x {r.shape[1]} hours, MF 1, -ab 3")
print(f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {cpu}, {cores} cpus, load average {load} before the run")
print(f"Radiance: rfluxmtx -n {cores} -ad {ad} + gendaymtx + dctimestep + rmtxop: {tr:.1f} s, "
      f"noise (1 sigma, median over sensors) {100 * np.median(noise_r):.2f} %, worst {100 * noise_r.max():.2f} %")
print(f"candela daylight --paths {paths}: {to:.1f} s, "
      f"noise {100 * np.median(noise_o):.2f} %, worst {100 * noise_o.max():.2f} %")
print(f"agreement: median |difference| {100 * np.median(rel(o, r)):.2f} %")
print(f"ratio {tr / to:.1f}x wall, {tr / to:.1f}x per core (both sides on {cores} cores)")
PY
