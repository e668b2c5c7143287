# Tip segmentation inference benchmark: the exported TorchScript segmenter in C++.
# bench/bench_seg.sh runs it next to the same weights under PyTorch eager in Python (SPEC §10).
if(TARGET lapfov_perception)
  lapfov_executable(bench_seg SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_seg.cpp
    DEPS lapfov::perception benchmark::benchmark)
  target_compile_definitions(bench_seg PRIVATE LAPFOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
# The whole perception step (bench/bench_perception.sh: against PyTorch eager in Python).
if(TARGET lapfov_runtime)
  lapfov_executable(bench_perception SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_perception.cpp
    DEPS lapfov::runtime lapfov::app)
  target_compile_definitions(bench_perception PRIVATE LAPFOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(bench_perception PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
endif()
