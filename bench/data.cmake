# Data benchmarks: read_frame with all label fields against the fields training uses, on a real
# sequence file, in the same run (LAPFOV_BENCH_SEQUENCES).
lapfov_executable(bench_data SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_data.cpp
  DEPS lapfov::data benchmark::benchmark)
