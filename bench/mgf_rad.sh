#!/usr/bin/env bash
# MGF <-> Radiance translation speed against Radiance's mgf2rad, rad2mgf and obj2rad
# (pyradiance wheel) on generated scenes, same run, with peak resident memory (GNU time).
# Usage: bench/mgf_rad.sh [TRIANGLES] (default 300000). Ratios above 1: candela is faster.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
N=${1:-300000}
cargo build --release -q -p candela-cli --bin candela
CANDELA=${CARGO_TARGET_DIR:-$PWD/target}/release/candela
PY=$PWD/.venv/bin/python
RB=$("$PY" -c 'import pyradiance,os;print(os.path.dirname(pyradiance.__file__))')/bin
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
"$PY" - "$WORK" "$N" <<'PY'
import random, sys
d, n = sys.argv[1], int(sys.argv[2])
r = random.Random(1)
with open(f"{d}/faces.mgf", "w") as f, open(f"{d}/faces.obj", "w") as o:
    f.write("m red =\n\tc\n\t\tcxy .6 .3\n\trd .5\n")
    for i in range(n):
        x, y, z = (r.uniform(-100, 100) for _ in range(3))
        k = i % 1000
        f.write(f"v a{k} =\n\tp {x:.4f} {y:.4f} {z:.4f}\nv b{k} =\n\tp {x+1:.4f} {y:.4f} {z:.4f}\n"
                f"v c{k} =\n\tp {x:.4f} {y+1:.4f} {z:.4f}\nf a{k} b{k} c{k}\n")
        o.write(f"v {x:.4f} {y:.4f} {z:.4f}\nv {x+1:.4f} {y:.4f} {z:.4f}\nv {x:.4f} {y+1:.4f} {z:.4f}\n"
                "f -3 -2 -1\n")
PY
"$RB/mgf2rad" "$WORK/faces.mgf" > "$WORK/faces.rad"
peak() { /usr/bin/time -f %M "$@" 2>&1 >/dev/null | tail -1; }
run() {
    local what=$1 ref=$2 ours=$3 input=$4
    local t_ref t_our m_ref m_our
    t_ref=$(best "$RB/$ref" "$input")
    t_our=$(best "$CANDELA" mgf "$ours" "$input")
    m_ref=$(peak "$RB/$ref" "$input")
    m_our=$(peak "$CANDELA" mgf "$ours" "$input")
    echo "  $what: $ref ${t_ref} s (${m_ref} KB), candela mgf $ours ${t_our} s (${m_our} KB)" \
         "$(awk -v a="$t_ref" -v b="$t_our" 'BEGIN { printf "ratio %.2fx", a / b }')"
}
echo "MGF translators ($(nproc) cpus), best of 3, $N triangles:"
run "MGF $(du -h "$WORK/faces.mgf" | cut -f1)" mgf2rad to-rad "$WORK/faces.mgf"
run "Radiance $(du -h "$WORK/faces.rad" | cut -f1)" rad2mgf from-rad "$WORK/faces.rad"
run "OBJ $(du -h "$WORK/faces.obj" | cut -f1)" obj2rad from-obj "$WORK/faces.obj"
