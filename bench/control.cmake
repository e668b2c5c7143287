# Control layer benchmarks: the servo tick against a naive dynamic-size/SVD implementation of the
# same math, measured in the same run (SPEC §10).
lapfov_executable(bench_control SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_control.cpp
  DEPS lapfov::control benchmark::benchmark)
target_include_directories(bench_control PRIVATE ${PROJECT_SOURCE_DIR}/tests/control)
