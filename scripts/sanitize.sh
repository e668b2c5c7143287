#!/usr/bin/env bash
# The ctest suite under AddressSanitizer + UndefinedBehaviorSanitizer (gcc, build-asan), then the
# threaded tests under ThreadSanitizer (build-tsan): the latest-value buffer, the UDP bridge, the
# UR real-time client, and (with LibTorch) deploy and the two-thread Deployment loop. Any report
# fails the test it happens in (halt_on_error), so the script's exit status is ctest's.
#   scripts/sanitize.sh              everything, with LibTorch (slow: LibTorch code under ASan)
#   scripts/sanitize.sh --no-torch   -DLAPFOV_WITH_TORCH=OFF: the layers without perception,
#                                    their tests and tools (the mode scripts/run_tests.sh, and
#                                    so CI, runs)
# Not built under the sanitizers: the malloc-guard tests (they replace malloc, as a sanitizer
# does: cmake/LapfovHelpers.cmake). Leaks inside libhdf5 on the malformed files the tests feed on purpose are suppressed
# (fuzz/lsan.supp). ASAN_DIR / TSAN_DIR (default build-asan / build-tsan), JOBS (default nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
TORCH=ON
[ "${1:-}" = "--no-torch" ] && TORCH=OFF
ASAN_DIR=${ASAN_DIR:-build-asan}
TSAN_DIR=${TSAN_DIR:-build-tsan}
JOBS=${JOBS:-$(nproc)}
export CCACHE_BASEDIR="$PWD"
# Build type "Sanitize": only the flags given (-O1 and line tables: reports with file:line).
configure() {  # DIR SANITIZER_FLAGS
  local flags="-O1 -g1 -fno-omit-frame-pointer $2"
  cmake -S . -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=Sanitize -DLAPFOV_WITH_TORCH="$TORCH" \
    -DLAPFOV_BUILD_BENCH=OFF -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="$2" >/dev/null
}

echo "[sanitize] ASan + UBSan in $ASAN_DIR (LibTorch $TORCH)"
configure "$ASAN_DIR" "-fsanitize=address,undefined"
start=$(date +%s)
cmake --build "$ASAN_DIR" -j "$JOBS"
echo "[sanitize] ASan build: $(($(date +%s) - start)) s"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0
export LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
start=$(date +%s)
status=0
ctest --test-dir "$ASAN_DIR" --output-on-failure -j "$JOBS" --timeout 1800 -LE slow || status=1
echo "[sanitize] ASan tests: $(($(date +%s) - start)) s"

echo "[sanitize] TSan in $TSAN_DIR (LibTorch $TORCH)"
configure "$TSAN_DIR" "-fsanitize=thread"
THREADED='^(LatestValue|UdpBridge|UrRealtime|UrScriptRobot)\.'
targets=(test_robot)
if [ "$TORCH" = ON ]; then
  THREADED='^(LatestValue|UdpBridge|UrRealtime|UrScriptRobot|Deploy|DeployLiveCamera|Deployment|FaultInjection)\.'
  targets+=(deploy test_deploy test_runtime)
fi
start=$(date +%s)
cmake --build "$TSAN_DIR" -j "$JOBS" --target "${targets[@]}"
echo "[sanitize] TSan build: $(($(date +%s) - start)) s"
# Thread pools of libraries Debian does not build with TSan hand work over through atomics TSan
# cannot see: every process runs OpenCV's loops on the calling thread (scripts/
# tsan_opencv_serial.cpp, preloaded: no TBB workers) and OpenBLAS (LibTorch's GEMM) on one thread;
# scripts/tsan.supp names the rest (GStreamer/GLib, GDAL's lock order).
c++ -shared -fPIC -O1 -I/usr/include/opencv4 scripts/tsan_opencv_serial.cpp \
  -o "$TSAN_DIR/libtsan_opencv_serial.so" -lopencv_core
export LD_PRELOAD="$(realpath "$TSAN_DIR")/libtsan_opencv_serial.so" OPENBLAS_NUM_THREADS=1
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp
start=$(date +%s)
ctest --test-dir "$TSAN_DIR" --output-on-failure -j "$JOBS" --timeout 1800 -R "$THREADED" \
  || status=1
echo "[sanitize] TSan tests: $(($(date +%s) - start)) s"
exit $status
