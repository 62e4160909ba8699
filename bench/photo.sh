#!/usr/bin/env bash
# End-to-end HDR photography, like for like: seven JPEG exposures read, aligned, the
# camera response recovered, merged and written as .hdr, by candela (median threshold
# bitmaps, the default cross-validated response) and by OpenCV (AlignMTB,
# CalibrateDebevec, MergeDebevec) on the same files in the same run. Both outputs are
# then checked against the true scene, so the two sides are seen to do the same work.
#
# Timing: OpenCV inside its Python process (from the first imread to the written file;
# interpreter and import start-up are outside); candela inside its process too, through
# the library (`cargo run --example photo_timing LIST OUT.hdr`, the same calls as
# `candela merge`), and, for reference, the `candela merge` process as a whole
# (start-up included). Each side's thread count and CPU time are printed, with the ratio
# of wall times and the ratio of CPU seconds (the per-core comparison, which is the fair
# one when one side runs on fewer cores than the other).
#
# PHOTO_MP sets the size (default 12 megapixels; PHOTO_MP=1 for a quick run),
# BENCH_RUNS the runs per side (default 3, best taken). Needs the conformance venv with
# opencv-python-headless. Peak resident memory is per process (/usr/bin/time -v), so
# OpenCV's includes the Python interpreter and numpy.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p candela-cli --bin candela
cargo build --release -q -p candela-photo --example photo_timing
TARGET=${CARGO_TARGET_DIR:-target}
[[ $TARGET = /* ]] || TARGET=$PWD/$TARGET
CANDELA=${CANDELA_BIN:-$TARGET/release/candela}
TIMING=$TARGET/release/examples/photo_timing
PY=${PYTHON:-$PWD/.venv/bin/python}
MP=${PHOTO_MP:-12}
RUNS=${BENCH_RUNS:-3}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
"$PY" bench/photo.py make "$WORK" "$MP"

# field NAME LINE: the value of NAME=... in LINE.
field() { sed -n "s/.*$1=\([^ ]*\).*/\1/p" <<<"$2"; }

# best_inside CMD...: over RUNS runs, the line with the smallest wall_s= (the command
# prints "... wall_s=W cpu_s=C threads=N" or "total_wall_s=W total_cpu_s=C threads=N"),
# with the peak RSS (MiB) of all runs appended.
best_inside() {
    local best="" bw=999999 rss=0
    for _ in $(seq "$RUNS"); do
        local out line w r
        out=$(/usr/bin/time -v "$@" 2>"$WORK/time.err")
        line=$(tail -n 1 <<<"$out")
        w=$(field 'wall_s' "$line")
        r=$(awk '/Maximum resident set size/ {print $6}' "$WORK/time.err")
        rss=$(( r > rss ? r : rss ))
        if awk -v a="$w" -v b="$bw" 'BEGIN { exit !(a < b) }'; then best=$line; bw=$w; fi
    done
    echo "$best rss_mib=$(( rss / 1024 ))"
}

# best_process CMD...: best wall time (s) of the whole process over RUNS runs.
best_process() {
    local b=999999
    for _ in $(seq "$RUNS"); do
        local s e
        s=$(date +%s.%N)
        "$@" >/dev/null 2>&1
        e=$(date +%s.%N)
        b=$(awk -v s="$s" -v e="$e" -v b="$b" 'BEGIN { t = e - s; print (t < b) ? t : b }')
    done
    echo "$b"
}

ours=$(best_inside "$TIMING" "$WORK/list.txt" "$WORK/ours.hdr")
cv=$(best_inside "$PY" bench/photo.py opencv "$WORK")
proc=$(best_process "$CANDELA" merge --list "$WORK/list.txt" -o "$WORK/cli.hdr")

t_ours=$(field total_wall_s "$ours"); c_ours=$(field total_cpu_s "$ours")
n_ours=$(field threads "$ours"); m_ours=$(field rss_mib "$ours")
t_cv=$(field wall_s "$cv"); c_cv=$(field cpu_s "$cv")
n_cv=$(field threads "$cv"); m_cv=$(field rss_mib "$cv")

echo "HDR merge, 7 JPEG exposures of ${MP} MP, $(nproc) cpus, best of ${RUNS}:"
printf '  OpenCV AlignMTB + CalibrateDebevec + MergeDebevec (in-process): %s s wall, %s CPU s, %s threads (%.2f cores busy), peak %s MiB\n' \
    "$t_cv" "$c_cv" "$n_cv" "$(awk -v c="$c_cv" -v t="$t_cv" 'BEGIN { print c / t }')" "$m_cv"
printf '  candela library, same job (in-process, photo_timing):         %s s wall, %s CPU s, %s threads (%.2f cores busy), peak %s MiB\n' \
    "$t_ours" "$c_ours" "$n_ours" "$(awk -v c="$c_ours" -v t="$t_ours" 'BEGIN { print c / t }')" "$m_ours"
printf '  candela merge, whole process (start-up included):             %s s wall\n' "$proc"
awk -v a="$t_cv" -v b="$t_ours" -v ca="$c_cv" -v cb="$c_ours" 'BEGIN {
    printf "  wall ratio %.2fx, CPU-seconds (per-core) ratio %.2fx (above 1: candela is faster)\n", a / b, ca / cb }'
if awk -v a="$c_cv" -v b="$t_cv" -v c="$c_ours" -v d="$t_ours" 'BEGIN { exit !(a / b < 1.3 || c / d < 1.3) }'; then
    echo "  a side kept fewer than 1.3 cores busy (single-threaded stages, or a loaded machine): the CPU-seconds ratio is the per-core comparison"
fi
echo "  quality against the true scene (16-pixel border left out):"
"$PY" bench/photo.py quality "$WORK" "$WORK/opencv.hdr" "$WORK/ours.hdr" "$WORK/cli.hdr" | sed 's/^/    /'
