#!/usr/bin/env bash
# End-to-end HDR photography: read, align, recover the response and merge seven JPEG
# exposures, then write .hdr — `candela merge` (median threshold bitmaps, Mitsunaga-Nayar)
# against the same OpenCV calls (AlignMTB, CalibrateDebevec, MergeDebevec) on the same
# files, same run. PHOTO_MP sets the size (default 12 megapixels; PHOTO_MP=1 for a quick
# run), BENCH_RUNS the runs per side (default 3, best taken). Needs the conformance venv
# with opencv-python-headless. Prints times, the ratio (above 1: candela is faster; target
# 2x) and each side's peak resident memory (/usr/bin/time -v).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p candela-cli --bin candela
TARGET=${CARGO_TARGET_DIR:-target}
[[ $TARGET = /* ]] || TARGET=$PWD/$TARGET
CANDELA=${CANDELA_BIN:-$TARGET/release/candela}
PY=${PYTHON:-$PWD/.venv/bin/python}
MP=${PHOTO_MP:-12}
RUNS=${BENCH_RUNS:-3}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
"$PY" bench/photo.py make "$WORK" "$MP"

# best_rss CMD...: best wall time (s) and peak RSS (MiB) of RUNS runs.
best_rss() {
    local b=999 rss=0
    for _ in $(seq "$RUNS"); do
        local s e r
        s=$(date +%s.%N)
        r=$(/usr/bin/time -v "$@" 2>&1 >/dev/null | awk '/Maximum resident set size/ {print $6}')
        e=$(date +%s.%N)
        b=$(echo "$s $e $b" | awk '{t=$2-$1; print (t<$3)?t:$3}')
        rss=$(( r > rss ? r : rss ))
    done
    echo "$b $(( rss / 1024 ))"
}

read -r t_ours m_ours < <(best_rss "$CANDELA" merge --list "$WORK/list.txt" -o "$WORK/ours.hdr")
read -r t_cv m_cv < <(best_rss "$PY" bench/photo.py opencv "$WORK")
echo "HDR merge, 7 JPEG exposures of ${MP} MP ($(nproc) cpus), best of ${RUNS}:"
echo "  OpenCV AlignMTB + CalibrateDebevec + MergeDebevec: ${t_cv} s, peak ${m_cv} MiB"
echo "  candela merge (align, Mitsunaga-Nayar, merge):     ${t_ours} s, peak ${m_ours} MiB"
awk -v a="$t_cv" -v b="$t_ours" 'BEGIN { printf "  ratio %.2fx (target >= 2x)\n", a / b }'
