#!/usr/bin/env bash
# MGF parse + reduce speed against Radiance's mgfilt (pyradiance wheel) on generated scenes,
# same run, with peak resident memory (GNU time). Usage: bench/mgf.sh [FACES] [SPHERES]
# (defaults 1000000 and 5000). Prints ratios (above 1: candela is faster).
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
FACES=${1:-1000000}
SPHERES=${2:-5000}
cargo build --release -q -p candela-cli --bin candela
CANDELA=${CARGO_TARGET_DIR:-$PWD/target}/release/candela
PY=$PWD/.venv/bin/python
RB=$("$PY" -c 'import pyradiance,os;print(os.path.dirname(pyradiance.__file__))')/bin
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
"$PY" - "$WORK" "$FACES" "$SPHERES" <<'PY'
import random, sys
d, nf, ns = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
r = random.Random(1)
with open(f"{d}/faces.mgf", "w") as f:
    for i in range(nf):
        x, y, z = (r.uniform(-100, 100) for _ in range(3))
        k = i % 1000
        f.write(f"v a{k} =\n\tp {x:.4f} {y:.4f} {z:.4f}\nv b{k} =\n\tp {x+1:.4f} {y:.4f} {z:.4f}\n"
                f"v c{k} =\n\tp {x:.4f} {y+1:.4f} {z:.4f}\nf a{k} b{k} c{k}\n")
with open(f"{d}/spheres.mgf", "w") as f:
    for i in range(ns):
        x, y, z = (r.uniform(-100, 100) for _ in range(3))
        k = i % 100
        f.write(f"v s{k} =\n\tp {x:.4f} {y:.4f} {z:.4f}\n\tn 0 0 1\nsph s{k} 1\nring s{k} .5 1\n")
PY
peak() { /usr/bin/time -f %M "$@" 2>&1 >/dev/null | tail -1; }
echo "MGF reduction ($(nproc) cpus), best of 3; $FACES triangles, $SPHERES spheres + rings:"
for f in faces spheres; do
    t_ref=$(best "$RB/mgfilt" f,v,p,xf "$WORK/$f.mgf")
    t_our=$(best "$CANDELA" mgf filter f,v,p,xf "$WORK/$f.mgf")
    t_st=$(best "$CANDELA" mgf stats "$WORK/$f.mgf")
    m_ref=$(peak "$RB/mgfilt" f,v,p,xf "$WORK/$f.mgf")
    m_our=$(peak "$CANDELA" mgf filter f,v,p,xf "$WORK/$f.mgf")
    echo "  $f.mgf ($(du -h "$WORK/$f.mgf" | cut -f1)): mgfilt f,v,p,xf ${t_ref} s (${m_ref} KB peak)," \
         "candela mgf filter f,v,p,xf ${t_our} s (${m_our} KB peak), candela mgf stats ${t_st} s"
    awk -v a="$t_ref" -v b="$t_our" -v c="$t_st" 'BEGIN {
        printf "    ratio filter %.2fx, stats (parse + reduce, no output) %.2fx (target >= 3x)\n", a / b, a / c }'
done
