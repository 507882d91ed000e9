#!/usr/bin/env bash
# libFuzzer targets for every parser of offnet-vk (fuzz/; issue 13 item 6).
#   scripts/ci/fuzz.sh [SECONDS] [TARGET...]   fuzz each TARGET (default: all) for SECONDS (default 60),
#                                           one after the other, then print a summary table
#   scripts/ci/fuzz.sh --repro FILE TARGET     run TARGET once on FILE (a finding or a regression)
#   scripts/ci/fuzz.sh --regressions [TARGET...]  run each target on its saved reproducers
#                                           (fuzz/regressions/<target>/*): fails until they are fixed
#   scripts/ci/fuzz.sh --list                  print the target names
# Builds build-fuzz/ (clang-14, libFuzzer + ASan + UBSan; installs nothing: scripts/setup.sh does).
# Each run starts from a fresh corpus, build-fuzz/corpus/<target>/: the hand-made seeds of
# fuzz/corpus/<target>/ plus the test fixtures and data samples, copied here. Findings (crash-,
# leak-, oom-, timeout- files) land in build-fuzz/findings/<target>/, logs in build-fuzz/logs/.
# Exit status: 0 clean, 1 when any target has findings (or did not run), 2 on a usage or tool error.
# Environment: FUZZ_BUILD_DIR (default build-fuzz), FUZZ_BUILD_JOBS (default 1),
# FUZZ_KEEP_GOING=1 (libFuzzer -fork=1 ignoring crashes, OOMs and timeouts: one run collects every
# finding instead of stopping at the first), FUZZ_ARGS (extra libFuzzer flags).
set -euo pipefail
cd "$(dirname "$0")/../.."

TARGETS=(npy torch_zip torch_legacy pickle safetensors json orfd_calib kitti_calib lidar_bin checkpoint point_cloud
  camera_yaml records eval_report portability_report)
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
# -rss_limit_mb also caps single allocations (libFuzzer's -malloc_limit_mb defaults to it): a small
# input that asks for a gigabyte is an amplification finding, even where the parser would catch
# the bad_alloc.
LIBFUZZER_LIMITS=(-rss_limit_mb=1024 -timeout=10)
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

usage() {
    sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

is_target() {
    local t
    for t in "${TARGETS[@]}"; do [ "$t" = "$1" ] && return 0; done
    return 1
}

check_tools() {
    local missing=()
    if command -v clang-14 >/dev/null && command -v clang++-14 >/dev/null; then
        local runtime
        runtime="$(clang++-14 -print-resource-dir)/lib/linux/libclang_rt.fuzzer-$(uname -m).a"
        [ -f "$runtime" ] || missing+=(libclang-rt-14-dev)
    else
        missing+=(clang-14 libclang-rt-14-dev)
    fi
    if [ ${#missing[@]} -gt 0 ]; then
        echo "fuzz.sh: missing ${missing[*]}; install them with" >&2
        echo "  sudo apt-get install -y --no-install-recommends ${missing[*]}    (or run scripts/setup.sh)" >&2
        exit 2
    fi
}

build() {  # build TARGET...
    check_tools
    local log="$BUILD/logs/build.log"
    mkdir -p "$BUILD/logs"
    if [ ! -f "$BUILD/CMakeCache.txt" ] &&
        ! cmake -S fuzz -B "$BUILD" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14 >"$log" 2>&1; then
        cat "$log" >&2
        exit 2
    fi
    if ! cmake --build "$BUILD" -j "${FUZZ_BUILD_JOBS:-1}" --target "${@/#/fuzz_}" >"$log" 2>&1; then
        tail -40 "$log" >&2
        echo "fuzz.sh: build failed (whole log: $log)" >&2
        exit 2
    fi
}

# ---- seed corpora --------------------------------------------------------------------------------
FIXTURES=tests/fixtures/checkpoint

is_zip() { [ "$(head -c 4 "$1" | od -An -tx1 | tr -d ' \n')" = 504b0304 ]; }

# Seeds over 64 KiB are left out: the largest seed sets -max_len, and one slow seed (e.g.
# tied_flood.pth, 1.6 s a run under ASan) drags every mutation of it.
MAX_SEED_BYTES=65536

copy_seeds() {  # copy_seeds DIR FILE...: skips what is missing (a glob that matched nothing)
    local dir=$1 f
    shift
    for f in "$@"; do
        [ -f "$f" ] || continue
        if [ "$(stat -c %s "$f")" -gt $MAX_SEED_BYTES ]; then
            echo "    (seed $f left out: over $MAX_SEED_BYTES bytes)"
            continue
        fi
        cp "$f" "$dir/"
    done
}

ZIP_FIXTURES=()
LEGACY_FIXTURES=()
classify_fixtures() {
    local f
    for f in "$FIXTURES"/*.pth; do
        if is_zip "$f"; then ZIP_FIXTURES+=("$f"); else LEGACY_FIXTURES+=("$f"); fi
    done
}

# The data.pkl of each zip fixture, for the pickle machine alone.
extract_pickles() {  # extract_pickles DIR
    local f
    for f in "${ZIP_FIXTURES[@]}"; do
        if command -v python3 >/dev/null; then
            python3 - "$f" "$1/$(basename "$f" .pth).data.pkl" 2>/dev/null <<'EOF' || true  # a damaged fixture: no seed
import sys, zipfile
with zipfile.ZipFile(sys.argv[1]) as z:
    names = [n for n in z.namelist() if n.endswith("/data.pkl")]
    if names:
        open(sys.argv[2], "wb").write(z.read(names[0]))
EOF
        elif command -v unzip >/dev/null; then
            unzip -p "$f" '*/data.pkl' >"$1/$(basename "$f" .pth).data.pkl" 2>/dev/null || true
        fi
    done
    find "$1" -name '*.data.pkl' -empty -delete
}

# The JSON header of each safetensors seed: u64 little-endian length, then the text.
extract_json_headers() {  # extract_json_headers DIR FILE...
    local dir=$1 f n
    shift
    for f in "$@"; do
        [ -f "$f" ] || continue
        n=$(od -An -tu8 -N8 "$f" | tr -d ' ')
        [ -n "$n" ] && [ "$n" -le 65536 ] && tail -c +9 "$f" | head -c "$n" >"$dir/$(basename "$f").json"
    done
    return 0
}

seed() {  # seed TARGET DIR
    local dir=$2 f f_name
    copy_seeds "$dir" fuzz/corpus/"$1"/*
    case $1 in
        npy)
            copy_seeds "$dir" "$FIXTURES"/*.npy
            # The small op fixtures: their shapes are what matters, big ones only slow mutation.
            local small_ops
            mapfile -t small_ops < <(find tests/fixtures/ops -name '*.npy' -size -16k)
            copy_seeds "$dir" "${small_ops[@]}" ;;
        torch_zip) copy_seeds "$dir" "${ZIP_FIXTURES[@]}" ;;
        torch_legacy) copy_seeds "$dir" "${LEGACY_FIXTURES[@]}" ;;
        pickle)
            extract_pickles "$dir"
            copy_seeds "$dir" "${LEGACY_FIXTURES[@]}" fuzz/corpus/torch_legacy/* ;;
        safetensors) copy_seeds "$dir" "$FIXTURES"/*.safetensors ;;
        json) extract_json_headers "$dir" "$FIXTURES"/*.safetensors fuzz/corpus/safetensors/* ;;
        orfd_calib) copy_seeds "$dir" data/orfd-examples/*/calib/*.txt ;;
        kitti_calib) copy_seeds "$dir" data/kitti-object/*/calib/*.txt data/kitti-road-sne/calib.txt ;;
        lidar_bin)
            # The head of each scan: 4000 bytes is whole records for both KITTI (16 B) and ORFD (20 B).
            while IFS= read -r f; do
                f_name=${f#data/}
                head -c 4000 "$f" >"$dir/${f_name//\//_}"
            done < <(find data -name '*.bin' 2>/dev/null) ;;
        checkpoint)
            copy_seeds "$dir" fuzz/corpus/torch_zip/* fuzz/corpus/torch_legacy/* fuzz/corpus/safetensors/*
            copy_seeds "$dir" "${ZIP_FIXTURES[@]}" "${LEGACY_FIXTURES[@]}" "$FIXTURES"/*.safetensors ;;
    esac
}

dict_for() {  # the -dict file of a target, or nothing
    case $1 in
        npy) echo fuzz/dict/npy.dict ;;
        torch_zip | torch_legacy | pickle) echo fuzz/dict/pickle.dict ;;
        safetensors | json | records | eval_report | portability_report) echo fuzz/dict/json.dict ;;
        orfd_calib | kitti_calib) echo fuzz/dict/calib.dict ;;
        checkpoint)  # libFuzzer takes one dictionary: the union
            cat fuzz/dict/pickle.dict fuzz/dict/json.dict >"$BUILD/checkpoint.dict"
            echo "$BUILD/checkpoint.dict" ;;
    esac
}

# Scratch files of the targets (see fuzz/fuzz_common.hpp) go to a folder removed after each run.
scratch_dir() {
    local base=/tmp
    [ -w /dev/shm ] && base=/dev/shm
    mktemp -d "$base/offnet-fuzz.XXXXXX"
}

# ---- one run -------------------------------------------------------------------------------------
ROWS=()
FAILED=0
FOUND=0

# The last value of libFuzzer's "KEY: N" (final stats "stat::KEY: N", status lines "cov: N").
last_number() { grep -oE "$1:? +[0-9]+" "$2" | tail -1 | grep -oE '[0-9]+$' || true; }

fuzz_target() {  # fuzz_target TARGET SECONDS
    local t=$1 secs=$2
    local corpus="$BUILD/corpus/$t" findings="$BUILD/findings/$t" log="$BUILD/logs/$t.log"
    rm -rf "$corpus"
    mkdir -p "$corpus" "$findings"
    echo "=== fuzz_$t: ${secs}s (log: $log)"
    seed "$t" "$corpus"
    local seeds start scratch
    seeds=$(find "$corpus" -type f | wc -l)
    echo "    $seeds seeds in $corpus"
    start="$BUILD/logs/$t.start"
    touch "$start"
    local args=(-max_total_time="$secs" "${LIBFUZZER_LIMITS[@]}" -print_final_stats=1
        -artifact_prefix="$findings/")
    local dict
    dict=$(dict_for "$t")
    [ -n "$dict" ] && args+=(-dict="$dict")
    [ "${FUZZ_KEEP_GOING:-0}" = 1 ] && args+=(-fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1)
    # shellcheck disable=SC2206  # FUZZ_ARGS is a list of flags
    args+=(${FUZZ_ARGS:-})
    scratch=$(scratch_dir)
    local status=0
    OFFNET_FUZZ_SCRATCH="$scratch" timeout --kill-after=30 $((secs + 300)) \
        "$BUILD/fuzz_$t" "${args[@]}" "$corpus" >"$log" 2>&1 || status=$?
    rm -rf "$scratch"

    local execs rate cov units found
    execs=$(last_number 'stat::number_of_executed_units' "$log")
    [ -n "$execs" ] || execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#' || true)
    rate=$(last_number 'stat::average_exec_per_sec' "$log")
    if [ -z "$rate" ] && [ -n "$execs" ]; then  # -fork: status lines give the current rate only
        local elapsed
        elapsed=$(grep -oE 'time: [0-9]+s' "$log" | tail -1 | tr -dc 0-9)
        rate=$((execs / ${elapsed:-1}))
    fi
    cov=$(last_number 'cov' "$log")
    units=$(($(find "$corpus" -type f | wc -l) - seeds))
    found=$(find "$findings" -maxdepth 1 -type f -newer "$start" \
        \( -name 'crash-*' -o -name 'leak-*' -o -name 'oom-*' -o -name 'timeout-*' \) | wc -l)
    if [ -z "$cov" ]; then
        FAILED=1
        found="did not run (exit $status)"
    fi
    [ "$found" = 0 ] || FOUND=1
    ROWS+=("$(printf '%-13s %10s %8s %6s %9s  %s' "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" "$units" "$found")")
}

print_summary() {
    echo
    printf '%-13s %10s %8s %6s %9s  %s\n' target execs execs/s cov new_units findings
    local row
    for row in "${ROWS[@]}"; do echo "$row"; done
    local t
    for t in "$@"; do
        local log="$BUILD/logs/$t.log"
        grep -qE '^(SUMMARY|==[0-9]+==ERROR)|FUZZ_CHECK failed|terminate called|runtime error:' "$log" 2>/dev/null || continue
        echo
        echo "--- $t ($log; artifacts in $BUILD/findings/$t/):"
        # Addresses and pids made alike, so that -fork's repeats of one bug count as one line.
        grep -E '^(SUMMARY|==[0-9]+==ERROR)|FUZZ_CHECK failed|terminate called|runtime error:' "$log" |
            sed -E 's/0x[0-9a-f]+/0x.../g; s/==[0-9]+==/==/; s/\(used: [0-9]+Mb/(used: ...Mb/' |
            sort | uniq -c | sort -rn | head -12
    done
}

# ---- modes ---------------------------------------------------------------------------------------
if [ "${1:-}" = --list ]; then
    printf '%s\n' "${TARGETS[@]}"
    exit 0
fi

if [ "${1:-}" = --repro ]; then
    if [ $# -ne 3 ] || [ ! -f "$2" ] || ! is_target "$3"; then usage; fi
    build "$3"
    scratch=$(scratch_dir)
    status=0
    OFFNET_FUZZ_SCRATCH="$scratch" "$BUILD/fuzz_$3" "${LIBFUZZER_LIMITS[@]}" "$2" || status=$?
    rm -rf "$scratch"
    exit $status
fi

if [ "${1:-}" = --regressions ]; then
    shift
    selected=("$@")
    [ ${#selected[@]} -gt 0 ] || selected=("${TARGETS[@]}")
    for t in "${selected[@]}"; do is_target "$t" || usage; done
    build "${selected[@]}"
    failures=0
    for t in "${selected[@]}"; do
        for f in fuzz/regressions/"$t"/*; do
            [ -f "$f" ] || continue
            scratch=$(scratch_dir)
            status=0
            OFFNET_FUZZ_SCRATCH="$scratch" "$BUILD/fuzz_$t" "${LIBFUZZER_LIMITS[@]}" "$f" >"$BUILD/logs/regression.log" 2>&1 ||
                status=$?
            if [ $status -eq 0 ]; then
                echo "pass  $t  $f"
            else
                why=$(grep -m1 -E '^SUMMARY|==ERROR|FUZZ_CHECK|terminate called|runtime error' "$BUILD/logs/regression.log" ||
                    echo "exit status $status")
                echo "FAIL  $t  $f: $why"
                failures=$((failures + 1))
            fi
            rm -rf "$scratch"
        done
    done
    [ $failures -eq 0 ] || { echo "$failures reproducer(s) still fail"; exit 1; }
    exit 0
fi

seconds=60
if [ $# -gt 0 ] && [[ $1 =~ ^[0-9]+$ ]]; then
    seconds=$1
    shift
fi
if [ "${1:-}" = -h ] || [ "${1:-}" = --help ]; then usage; fi
selected=("$@")
[ ${#selected[@]} -gt 0 ] || selected=("${TARGETS[@]}")
for t in "${selected[@]}"; do is_target "$t" || { echo "fuzz.sh: unknown target '$t'" >&2; usage; }; done

build "${selected[@]}"
classify_fixtures
for t in "${selected[@]}"; do fuzz_target "$t" "$seconds"; done
print_summary "${selected[@]}"
[ $FOUND -eq 0 ] && [ $FAILED -eq 0 ] || exit 1
