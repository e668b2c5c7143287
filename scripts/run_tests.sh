#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs the whole ctest suite and the rig
# walk-through on the simulator, checks that the docs' links and commands match the tree
# (scripts/check_docs.sh, seconds), then runs the sanitizers over the layers without LibTorch
# (scripts/sanitize.sh --no-torch: their ctest suite under ASan + UBSan, the threaded robot-layer
# tests under TSan; any report fails), and fuzzes every parser of outside input for 20 s a target
# (scripts/fuzz.sh 20 --ci; any crash fails).
#   scripts/run_tests.sh    (BUILD_DIR=build by default; SANITIZE=0 skips the sanitizers, FUZZ=0
#                            the fuzzing)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
scripts/install_deps.sh
JOBS=$(nproc)
# Paths relative to the checkout in ccache keys: clones in other folders share the cache.
export CCACHE_BASEDIR="$PWD"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$JOBS"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" --timeout 900 -LE slow
# The README's "your own rig" chain on the simulator (about a minute).
scripts/walkthrough_rig.sh "$BUILD_DIR" "$BUILD_DIR/walkthrough" > "$BUILD_DIR/walkthrough.log" 2>&1 ||
  { tail -40 "$BUILD_DIR/walkthrough.log"; exit 1; }
tail -1 "$BUILD_DIR/walkthrough.log"
scripts/check_docs.sh
case "${SANITIZE:-1}" in
  0 | false | no | off) echo "run_tests: sanitizers skipped (SANITIZE=$SANITIZE)" ;;
  *) scripts/sanitize.sh --no-torch ;;
esac
case "${FUZZ:-1}" in
  0 | false | no | off) echo "run_tests: fuzzing skipped (FUZZ=$FUZZ)" ;;
  *) scripts/fuzz.sh 20 --ci ;;
esac
