# Benchmarks per part: each <part>.cmake defines its Google Benchmark targets.
include(${CMAKE_CURRENT_SOURCE_DIR}/data.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/control.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/planning.cmake)
if(LAPFOV_WITH_TORCH)
  include(${CMAKE_CURRENT_SOURCE_DIR}/seg.cmake)
endif()
