#!/usr/bin/env bash
# Renderer benchmarks, each printing a ratio against Radiance on this machine in this run:
#  1. equal-error speed on the demo office: rpict at the settings `rad` derives for
#     QUALITY=MEDIUM, DETAIL=MEDIUM, VARIABILITY=HIGH, INDIRECT=2 (the usual choice for a
#     daylit interior; printed), its RMS error against a converged reference, and the time
#     candela render needs for the same RMS error (raw and --denoise; sample counts
#     double until the error is reached, then bisect three times below that);
#  2. primary-ray throughput on a 1M-triangle height field vs rtrace -ab 0 (obj2mesh);
#  3. BVH build of 10M triangles: time and peak memory.
# Environment: RES (picture size, default 512), REF_SPP (reference samples/pixel, 1024),
# TRIS (triangles for 2, default 1000000), BVH_TRIS (for 3, default 10000000); SKIP_EQUAL=1
# skips part 1 (the slow one).
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/common.sh
RES=${RES:-512}
REF_SPP=${REF_SPP:-1024}
TRIS=${TRIS:-1000000}
BVH_TRIS=${BVH_TRIS:-10000000}
PY=${PYTHON:-.venv/bin/python}
RADBIN=$("$PY" -c 'import pyradiance, pathlib; print(pathlib.Path(pyradiance.__file__).parent / "bin")')
export PATH="$RADBIN:$PATH" RAYPATH=".:$RADBIN/../lib"
cargo build --release -q -p candela-cli --bin candela
cargo build --release -q -p candela-render --example bvh_build
CANDELA=$PWD/target/release/candela
BVH=$PWD/target/release/examples/bvh_build
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
SCENE=crates/candela-cli/src/demo_scene
cp "$SCENE"/office.mgf "$SCENE"/troffer.ies "$SCENE"/office.vf "$W"/
SKY=(--sky clear --date 2026-03-21 --time 10:30 --lat 52 --lon 4.4 --tz 1)
now() { date +%s.%N; }
rmse() { # relative RMS of luminance between two pictures (decoded by candela into sRGB PFM)
    "$CANDELA" convert "$1" "$W/a.pfm" 2>/dev/null
    "$CANDELA" convert "$2" "$W/b.pfm" 2>/dev/null
    "$PY" - "$W/a.pfm" "$W/b.pfm" <<'PY'
import sys, numpy as np
def read(p):
    b = open(p, "rb").read()
    head, dims, scale, data = b.split(b"\n", 3)
    w, h = map(int, dims.split())
    a = np.frombuffer(data, "<f4" if float(scale) < 0 else ">f4").reshape(h, w, 3)
    # The PFM scale is +-1/EXPOSURE: values times |scale| are radiance.
    return 179 * abs(float(scale)) * (a @ np.array([0.2126, 0.7152, 0.0722]))
a, b = read(sys.argv[1]), read(sys.argv[2])
print(np.sqrt(np.mean((a - b) ** 2)) / b.mean())
PY
}

if [ -z "${SKIP_EQUAL:-}" ]; then
echo "== 1. equal-error speed, demo office at ${RES}x${RES} =="
(cd "$W" && mgf2rad office.mgf > office.rad 2>/dev/null)
(cd "$W" && gensky 3 21 10.5 -y 2026 +s -a 52 -o -4.4 -m -15 > sky.rad && cat >> sky.rad <<'SKY'
skyfunc glow sky_glow
0
0
4 1 1 1 0
sky_glow source sky
0
0
4 0 0 1 180
skyfunc glow ground_glow
0
0
4 1 1 1 0
ground_glow source ground
0
0
4 0 0 -1 180
SKY
)
cat > "$W/o.rif" <<RIF
ZONE= Interior 0 4 0 5 0 2.8
scene= sky.rad office.rad
QUALITY= MEDIUM
DETAIL= MEDIUM
VARIABILITY= HIGH
INDIRECT= 2
RESOLUTION= $RES
view= office -vf office.vf
OCTREE= o.oct
RIF
RPICT=$(cd "$W" && rad -n o.rif | grep rpict | sed 's/^[[:space:]]*//; s/ > .*//')
PFILT=$(cd "$W" && rad -n o.rif | grep pfilt | sed 's/^[[:space:]]*//; s/ o_office.unf.*//')
echo "rad QUALITY=MEDIUM gives: $RPICT | $PFILT"
(cd "$W" && oconv sky.rad office.rad > o.oct)
t0=$(now); (cd "$W" && $RPICT > o.unf && $PFILT o.unf > rpict.hdr); t1=$(now)
T_RPICT=$(echo "$t0 $t1" | awk '{print $2-$1}')
XY=$(getinfo -d < "$W/rpict.hdr" | awk '{print $4, $2}')
read -r X Y <<<"$XY"
echo "rpict: ${X}x${Y} in ${T_RPICT} s"
echo "reference: candela render ${REF_SPP} spp (raw)..."
"$CANDELA" render "$W/office.mgf" -o "$W/ref.hdr" -vf "$W/office.vf" -x "$X" -y "$Y" --spp "$REF_SPP" --seed 99 "${SKY[@]}" -q
E_RPICT=$(rmse "$W/rpict.hdr" "$W/ref.hdr")
echo "rpict relative RMS error of luminance: $E_RPICT"
render_at() { # render_at SPP FLAGS...: sets T (seconds) and E (relative RMS)
    local spp=$1; shift
    local t0 t1
    t0=$(now)
    "$CANDELA" render "$W/office.mgf" -o "$W/c.hdr" -vf "$W/office.vf" -x "$X" -y "$Y" --spp "$spp" "$@" "${SKY[@]}" -q
    t1=$(now)
    T=$(echo "$t0 $t1" | awk '{print $2-$1}')
    E=$(rmse "$W/c.hdr" "$W/ref.hdr")
}
passes() { awk -v e="$1" -v r="$E_RPICT" 'BEGIN{exit !(e <= r)}'; }
for mode in raw denoise; do
    flag=(); [ "$mode" = denoise ] && flag=(--denoise)
    T_EQ=""; SPP_EQ=""; lo=0
    for spp in 1 2 4 8 16 32 64 128 256; do
        render_at "$spp" "${flag[@]}"
        echo "  candela $mode $spp spp: ${T} s, relative RMS $E"
        if passes "$E"; then T_EQ=$T; SPP_EQ=$spp; break; fi
        lo=$spp
    done
    # The doubling overshoots: bisect between the last failing and the first passing
    # sample count (three steps: within an eighth of the interval).
    if [ -n "$SPP_EQ" ] && [ "$lo" -gt 0 ]; then
        hi=$SPP_EQ
        for _ in 1 2 3; do
            mid=$(( (lo + hi) / 2 ))
            [ "$mid" -le "$lo" ] && break
            render_at "$mid" "${flag[@]}"
            echo "  candela $mode $mid spp: ${T} s, relative RMS $E"
            if passes "$E"; then hi=$mid; T_EQ=$T; SPP_EQ=$mid; else lo=$mid; fi
        done
    fi
    if [ -n "$T_EQ" ]; then
        echo "equal-error ratio ($mode, $SPP_EQ spp): rpict ${T_RPICT} s / candela ${T_EQ} s = $(echo "$T_RPICT $T_EQ" | awk '{printf "%.2f", $1/$2}')x (target >= 3x)"
    else
        echo "equal-error ratio ($mode): candela did not reach rpict's error within 256 spp"
    fi
done

fi
echo "== 2. primary rays on a ${TRIS}-triangle height field =="
"$PY" - "$W" "$TRIS" <<'PY'
import sys, math, numpy as np
w, tris = sys.argv[1], int(sys.argv[2])
n = int(math.sqrt(tris / 2)) + 1
x, y = np.meshgrid(np.linspace(0, 10, n), np.linspace(0, 10, n))
z = 0.3 * np.sin(3 * x) * np.cos(2 * y)
with open(f"{w}/hf.mgf", "w") as f, open(f"{w}/hf.obj", "w") as o:
    f.write("m ground =\n\tc\n\trd 0.5\n")
    for i, (a, b, c) in enumerate(zip(x.ravel(), y.ravel(), z.ravel())):
        f.write(f"v v{i} =\n\tp {a:.5f} {b:.5f} {c:.5f}\n")
        o.write(f"v {a:.5f} {b:.5f} {c:.5f}\n")
    for r in range(n - 1):
        for k in range(n - 1):
            i = r * n + k
            f.write(f"f v{i} v{i+1} v{i+n+1}\nf v{i} v{i+n+1} v{i+n}\n")
            o.write(f"f {i+1} {i+2} {i+n+2}\nf {i+1} {i+n+2} {i+n+1}\n")
rng = np.random.default_rng(1)
m = 1_000_000
p = np.column_stack([rng.uniform(0, 10, m), rng.uniform(0, 10, m), np.full(m, 5.0)])
d = np.column_stack([rng.normal(0, .1, m), rng.normal(0, .1, m), -np.ones(m)])
d /= np.linalg.norm(d, axis=1)[:, None]
np.savetxt(f"{w}/rays.txt", np.hstack([p, d]), fmt="%.5f")
print(f"{2 * (n - 1) ** 2} triangles, {m} rays")
PY
(cd "$W" && obj2mesh hf.obj hf.rtm && printf 'void plastic ground\n0\n0\n5 .5 .5 .5 0 0\nground mesh hf\n1 hf.rtm\n0\n0\n' > hf.rad && oconv hf.rad > hf.oct)
# "Load" is a run with one ray: rtrace reads a mesh instance only when a ray first meets it.
head -n 1 "$W/rays.txt" > "$W/none.txt"
timed() { local t0 t1; t0=$(now); "$@" > /dev/null; t1=$(now); echo "$t0 $t1" | awk '{print $2-$1}'; }
t_load_r=$(cd "$W" && timed rtrace -h -ab 0 hf.oct < none.txt)
t_r=$(cd "$W" && timed rtrace -h -ab 0 hf.oct < rays.txt)
t_load_c=$(cd "$W" && timed "$CANDELA" trace hf.mgf --spp 1 --bounces 0 < none.txt 2>/dev/null)
t_c=$(cd "$W" && timed "$CANDELA" trace hf.mgf --spp 1 --bounces 0 < rays.txt 2>/dev/null)
echo "rtrace -ab 0: load ${t_load_r} s, total ${t_r} s; candela trace --bounces 0: load ${t_load_c} s, total ${t_c} s"
echo "primary-ray ratio (ray time, load subtracted): $(echo "$t_r $t_load_r $t_c $t_load_c" | awk '{printf "%.2f", ($1-$2)/($3-$4)}')x (target >= 3x)"

echo "== 3. BVH build =="
/usr/bin/env time -f "peak RSS %M KiB" "$BVH" "$BVH_TRIS" 2>&1
