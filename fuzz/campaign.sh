#!/usr/bin/env bash
# Run fuzz targets one after another with the campaign's bounds: N executions each (default
# 1,000,000), one process, 10 s per input, 2 GiB resident, 1 GiB per allocation.
#
#   cd fuzz && cargo +nightly fuzz build        # AddressSanitizer, debug assertions
#   fuzz/seeds.sh                               # seed corpora
#   fuzz/campaign.sh [-n RUNS] [-t SECONDS] [-k] [TARGET...] # default: every target
#
# -t stops each target after SECONDS of fuzzing even when it has not reached RUNS
# (libFuzzer's -max_total_time), for a campaign with a deadline.
#
# -k keeps going after a finding: libFuzzer's fork mode with one child at a time, which
# saves every crashing, hanging or out-of-memory input and goes on fuzzing (the mode for
# finding all there is before fixing); without it the fuzzer stops at the first one.
#
# Logs go to fuzz/logs/TARGET.log (the last lines hold the final coverage and the
# executions per second), crashing, hanging and memory-hungry inputs to
# fuzz/artifacts/TARGET/. Each fuzzer runs in an empty scratch folder, so that MGF `i`
# and IES `TILT=` names resolve to nothing on the machine.
set -uo pipefail

fuzz=$(cd "$(dirname "$0")" && pwd)
runs=1000000
keep_going=()
max_time=()
while [ $# -gt 0 ]; do
    case $1 in
    -n)
        runs=$2
        shift 2
        ;;
    -t)
        max_time=(-max_total_time="$2")
        shift 2
        ;;
    -k)
        keep_going=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
        shift
        ;;
    *) break ;;
    esac
done
bin="$fuzz/target/x86_64-unknown-linux-gnu/release"
all=(decode_radiance decode_tiff decode_openexr decode_pfm decode_png decode_jpeg
    parse_mgf parse_ies parse_eulumdat parse_exposure_list parse_rsp decode_frame decode_image
    spectrum_text)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

mkdir -p "$fuzz/logs"
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for t in "${targets[@]}"; do
    case $t in
    decode_*) max_len=65536 ;;
    *) max_len=32768 ;;
    esac
    dict=()
    case $t in
    parse_mgf) dict=(-dict="$fuzz/dict/mgf.dict") ;;
    parse_ies) dict=(-dict="$fuzz/dict/ies.dict") ;;
    parse_eulumdat) dict=(-dict="$fuzz/dict/eulumdat.dict") ;;
    parse_exposure_list) dict=(-dict="$fuzz/dict/exposure_list.dict") ;;
    parse_rsp) dict=(-dict="$fuzz/dict/rsp.dict") ;;
    esac
    mkdir -p "$fuzz/corpus/$t" "$fuzz/artifacts/$t"
    echo "== $t: $runs runs" >&2
    start=$(date +%s)
    : >"$fuzz/logs/$t.log"
    done_runs=0
    # A run stopped from outside (SIGINT/SIGTERM: exit 72) goes on from its corpus until
    # the executions add up; the log keeps every part.
    while [ "$done_runs" -lt "$runs" ]; do
        # The exposure-list target writes each input to a file: keep it in memory.
        (cd "$scratch" && TMPDIR=$(test -d /dev/shm && echo /dev/shm || echo "$scratch") \
            "$bin/$t" "$fuzz/corpus/$t" "${dict[@]}" "${keep_going[@]}" "${max_time[@]}" \
            -runs=$((runs - done_runs)) -max_len="$max_len" -timeout=10 \
            -rss_limit_mb=2048 -malloc_limit_mb=1024 \
            -print_final_stats=1 -artifact_prefix="$fuzz/artifacts/$t/") \
            >"$fuzz/logs/$t.part" 2>&1
        rc=$?
        cat "$fuzz/logs/$t.part" >>"$fuzz/logs/$t.log"
        last=$(grep -aoE '^#[0-9]+' "$fuzz/logs/$t.part" | tail -1 | tr -d '#')
        done_runs=$((done_runs + ${last:-0}))
        [ "$rc" -eq 72 ] || break
        echo "   interrupted at $done_runs runs; going on" >&2
    done
    rm -f "$fuzz/logs/$t.part"
    echo "   exit $rc after $(($(date +%s) - start)) s, $done_runs runs: $(grep -aE '^#[0-9]+' "$fuzz/logs/$t.log" | tail -1)" >&2
done
