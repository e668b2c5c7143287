# Benchmarks per part: each <part>.cmake defines its Google Benchmark targets.
foreach(part data control seg depth planning)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake)
  endif()
endforeach()
