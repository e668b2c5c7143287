# Planning benchmarks: the view generator's per-frame rule against the sort-based and
# nth_element-based implementations of the same rule, in the same run (SPEC §10).
lapfov_executable(bench_planning SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_planning.cpp
  DEPS lapfov::planning benchmark::benchmark)
