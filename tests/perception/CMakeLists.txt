# Training/evaluation executables, per part (seg.cmake: segmentation, depth.cmake: RoboDepth).
if(LAPFOV_WITH_TORCH)
  include(${CMAKE_CURRENT_SOURCE_DIR}/seg.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/depth.cmake)
  # Shared by both parts: the trainers' checkpoint and the network input conversion.
  lapfov_test(test_checkpoint SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_checkpoint.cpp
    DEPS lapfov::perception nlohmann_json::nlohmann_json LABELS unit)
  lapfov_test(test_preprocess SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_preprocess.cpp
    DEPS lapfov::perception LABELS unit)
  # The serving thread count, read back from OpenMP (LibTorch's intra-op runtime on Debian:
  # libgomp, the compiler's own). Where the compiler has no OpenMP the test is not built.
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    lapfov_test(test_inference_threads
      SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_inference_threads.cpp
      DEPS lapfov::perception OpenMP::OpenMP_CXX LABELS unit)
  endif()
  # Data-parallel training's process group (two ranks as threads; skipped without c10d Gloo).
  lapfov_test(test_distributed SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_distributed.cpp
    DEPS lapfov::perception LABELS unit)
endif()
