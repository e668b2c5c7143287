#!/usr/bin/env bash
# The safety limiter's randomized check at 10^6 ticks (ctest runs 10^5): random requests from
# 0.01x to 100x the limits with NaN / Inf / huge values injected, on a consistent arm; counts the
# commands beyond the speed, joint-velocity and acceleration limits (must be 0). Needs a build
# with -DLAPFOV_BUILD_BENCH=ON.
#
#   scripts/limiter_randomized.sh [BUILD_DIR] [TICKS] [SEED]
source "$(dirname "$0")/lib.sh"
"$BIN/limiter_randomized" "${2:-1000000}" "${3:-2021}"
