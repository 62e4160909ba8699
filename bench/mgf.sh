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
# Like for like: both sides read the same file and write the same reduced MGF (faces,
# vertices, points, transforms kept) to a file; the outputs' face counts are compared.
# mgfilt is single-threaded; candela runs two threads (a read-ahead thread that reads,
# joins and splits lines, and the parser that handles them), so the per-core ratio is
# half the wall ratio. `mgf stats` (parse + reduce, no output) is printed for reference
# only: it does less work than mgfilt.
echo "MGF reduction, best of 3, mgfilt 1 thread, candela 2 threads; $FACES triangles, $SPHERES spheres + rings:"
for f in faces spheres; do
    in="$WORK/$f.mgf"
    t_ref=$(best sh -c "'$RB/mgfilt' f,v,p,xf '$in' > '$WORK/ref.mgf'")
    t_our=$(best sh -c "'$CANDELA' mgf filter f,v,p,xf '$in' > '$WORK/our.mgf'")
    t_st=$(best "$CANDELA" mgf stats "$in")
    m_ref=$(peak "$RB/mgfilt" f,v,p,xf "$in")
    m_our=$(peak "$CANDELA" mgf filter f,v,p,xf "$in")
    n_ref=$(grep -c '^f ' "$WORK/ref.mgf" || true)
    n_our=$(grep -c '^f ' "$WORK/our.mgf" || true)
    echo "  $f.mgf ($(du -h "$in" | cut -f1)): mgfilt f,v,p,xf ${t_ref} s (${m_ref} KB peak, $n_ref faces out)," \
         "candela mgf filter f,v,p,xf ${t_our} s (${m_our} KB peak, $n_our faces out); candela mgf stats ${t_st} s"
    awk -v a="$t_ref" -v b="$t_our" 'BEGIN {
        printf "    ratio filter vs mgfilt, same output: %.2fx wall (target >= 3x), %.2fx per core\n", a / b, a / b / 2 }'
    [ "$n_ref" = "$n_our" ] || { echo "the two outputs have different face counts" >&2; exit 1; }
done
