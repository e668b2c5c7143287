#!/usr/bin/env bash
# Fuzzes every parser of outside input (fuzz/, libFuzzer). Builds the fuzz targets in build-fuzz
# with clang-14 (the libraries with libFuzzer's coverage and ASan/UBSan, no LibTorch), runs each
# for SECONDS (default 20) from its seed corpus fuzz/corpus/<target>/, replays that corpus and
# the inputs of past findings fuzz/regressions/<target>/, and prints one row per target: inputs
# executed, coverage (libFuzzer's cov: edges, ft: features), crashes.
#   scripts/fuzz.sh [SECONDS [TARGET...]]   (BUILD_DIR=build-fuzz, JOBS=nproc; default: all)
#   scripts/fuzz.sh 20 --ci                 the targets CI runs: all but the two that mutate HDF5
#                                           files byte by byte (below), with SEED=1
# SEED: libFuzzer's -seed (default 0: a new one each run; --ci: 1).
# The HDF5 readers have two targets each: `sequence_h5` / `heatmap_h5` mutate a file's bytes,
# `*_h5_objects` mutate the objects of a file that libhdf5 then writes (fuzz/h5_objects.hpp).
# The byte-level ones find crashes inside libhdf5 1.10.8's own decoder within seconds to minutes,
# which no reader on that library can prevent, so CI runs the objects form.
# A crash's input is kept in BUILD_DIR/fuzz-runs/<target>/ (the exit status is then 1). New
# corpus entries go there too, never into fuzz/corpus/. Inputs that crash inside libhdf5 itself
# are kept in fuzz/known_hdf5/ and not replayed (docs/RESULTS.md).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-20}
[[ "$SECONDS_PER_TARGET" =~ ^[1-9][0-9]*$ ]] ||
  { echo "fuzz.sh: SECONDS must be a whole number of seconds, got '$SECONDS_PER_TARGET'" >&2; exit 2; }
BUILD_DIR=${BUILD_DIR:-build-fuzz}
JOBS=${JOBS:-$(nproc)}
CI_TARGETS=(sequence_h5_objects heatmap_h5_objects pose_csv calibration_yaml config_yaml
            model_card ur_state udp_packet)
ALL_TARGETS=(sequence_h5 heatmap_h5 "${CI_TARGETS[@]}")
shift $(($# > 0 ? 1 : 0))
if [ $# -eq 0 ]; then
  TARGETS=("${ALL_TARGETS[@]}")
elif [ "$1" = --ci ]; then
  TARGETS=("${CI_TARGETS[@]}")
  SEED=${SEED:-1}  # the same mutations every CI run: what it finds, it finds again
else
  TARGETS=("$@")
  for t in "${TARGETS[@]}"; do
    [[ " ${ALL_TARGETS[*]} " == *" $t "* ]] ||
      { echo "fuzz.sh: no target '$t' (${ALL_TARGETS[*]})" >&2; exit 2; }
  done
fi
export CCACHE_BASEDIR="$PWD"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DLAPFOV_BUILD_FUZZ=ON \
  -DLAPFOV_WITH_TORCH=OFF -DLAPFOV_BUILD_TESTS=OFF -DLAPFOV_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS" --target fuzzers
# A file may declare any size: a request libhdf5 cannot satisfy is a failed read (malloc gives
# NULL, as glibc does for a terabyte), not an abort; operator new still throws (a finding when
# it escapes a reader). Leaks inside libhdf5 are suppressed (fuzz/lsan.supp).
export ASAN_OPTIONS=allocator_may_return_null=1:detect_leaks=1
export LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1

fuzz_stat() { sed -n "s/^stat::$1: *//p" "$2" | tail -1; }
# Where a crash is: the first stack frame of the report that is neither a sanitizer interceptor
# nor libFuzzer's; "libhdf5" when that frame is inside libhdf5 (its own bugs on malformed files,
# kept in fuzz/known_hdf5/), "ours" otherwise (an abort of the fuzz target's checks included);
# "oom" for libFuzzer's memory limit (see the log for what held the memory).
crash_site() {
  awk '/^ +#[0-9]+ 0x/ && !/interceptor|in (memcpy|memmove|memset|malloc|calloc|realloc|free) |libclang_rt|sanitizer|fuzzer::|libc\.so|sysdeps|in __mem/ {
         print (/libhdf5/ ? "libhdf5" : "ours"); found = 1; exit }
       END { if (!found) print "ours" }' "$1"
}
status=0
rows=()
for t in "${TARGETS[@]}"; do
  run="$BUILD_DIR/fuzz-runs/$t"
  rm -rf "$run"
  mkdir -p "$run/corpus" "$run/artifacts"
  bin="$BUILD_DIR/fuzz/fuzz_$t"
  inputs=("fuzz/corpus/$t")
  [ -d "fuzz/regressions/$t" ] && inputs+=("fuzz/regressions/$t")
  "$bin" -max_total_time="$SECONDS_PER_TARGET" -seed="${SEED:-0}" -print_final_stats=1 \
    -timeout=25 -rss_limit_mb=4096 -artifact_prefix="$run/artifacts/" "$run/corpus" "fuzz/corpus/$t" \
    >"$run/fuzz.log" 2>&1 || true
  # Replay: the seed corpus and past findings, each input once (no mutation).
  replay=ok
  "$bin" -runs=0 -rss_limit_mb=4096 -artifact_prefix="$run/artifacts/replay-" "${inputs[@]}" \
    >"$run/replay.log" 2>&1 || replay=FAILED
  execs=$(fuzz_stat number_of_executed_units "$run/fuzz.log")
  cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$run/fuzz.log" | tail -1 || true)
  crashes=$(find "$run/artifacts" -type f | wc -l)
  if [ "$crashes" -ne 0 ]; then
    site=$(crash_site "$run/fuzz.log")
    grep -q "ERROR: libFuzzer: out-of-memory" "$run/fuzz.log" && site=oom
    crashes="$crashes ($site)"
  fi
  [ "$crashes" = 0 ] && [ "$replay" = ok ] || status=1
  rows+=("$(printf '| %-19s | %10s | %-18s | %-11s | %-6s |' "$t" "${execs:-?}" "${cov:-?}" \
    "$crashes" "$replay")")
done
echo
echo "fuzz: ${SECONDS_PER_TARGET} s per target ($BUILD_DIR/fuzz-runs/<target>/fuzz.log)"
printf '| %-19s | %10s | %-18s | %-11s | %-6s |\n' target executions coverage crashes replay
echo "|---------------------|------------|--------------------|-------------|--------|"
printf '%s\n' "${rows[@]}"
exit $status
