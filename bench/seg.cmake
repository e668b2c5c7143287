# Tip segmentation inference benchmark: the exported TorchScript segmenter in C++.
# bench/bench_seg.sh runs it next to the same weights under PyTorch eager in Python (SPEC §10).
if(TARGET lapfov_perception)
  lapfov_executable(bench_seg SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_seg.cpp
    DEPS lapfov::perception benchmark::benchmark)
  target_compile_definitions(bench_seg PRIVATE LAPFOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
