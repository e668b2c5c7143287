# Control layer benchmarks: the servo tick against a naive dynamic-size/SVD implementation of the
# same math, measured in the same run (SPEC §10).
lapfov_executable(bench_control SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_control.cpp
  DEPS lapfov::control benchmark::benchmark)
target_include_directories(bench_control PRIVATE ${PROJECT_SOURCE_DIR}/tests/control)
# The limiter's randomized check at 10^6 ticks (scripts/limiter_randomized.sh; ctest runs 10^5).
lapfov_executable(limiter_randomized SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/limiter_randomized.cpp
  DEPS lapfov::control)
target_include_directories(limiter_randomized PRIVATE ${PROJECT_SOURCE_DIR}/tests)
