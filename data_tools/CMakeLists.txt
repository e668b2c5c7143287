lapfov_executable(synth_phantom SOURCES synth_phantom.cpp
  DEPS lapfov::sim lapfov::data lapfov::app nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc Threads::Threads)
# With LibTorch it can also write /tool_mask from a segmenter (--tool-seg-model).
set(_import_deps lapfov::data lapfov::app)
if(LAPFOV_WITH_TORCH AND TARGET lapfov::perception)
  list(APPEND _import_deps lapfov::perception)
endif()
lapfov_executable(import_sequence SOURCES import_sequence.cpp DEPS ${_import_deps})
if(LAPFOV_WITH_TORCH AND TARGET lapfov::perception)
  target_compile_definitions(import_sequence PRIVATE LAPFOV_IMPORT_WITH_SEG=1)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/heatmap.cmake)
lapfov_executable(inspect_sequence SOURCES inspect_sequence.cpp
  DEPS lapfov::data lapfov::app nlohmann_json::nlohmann_json)
lapfov_executable(import_segmentation SOURCES import_segmentation.cpp
  DEPS lapfov::data lapfov::app opencv_core)
# Calibration: board views -> calibration YAML; synth_board renders views with ground truth.
lapfov_executable(calibrate_camera SOURCES calibrate_camera.cpp
  DEPS lapfov::data lapfov::app opencv_imgcodecs)
lapfov_executable(calibrate_hand_eye SOURCES calibrate_hand_eye.cpp
  DEPS lapfov::data lapfov::app opencv_imgcodecs)
lapfov_executable(synth_board SOURCES synth_board.cpp
  DEPS lapfov::sim lapfov::data lapfov::app opencv_imgcodecs opencv_imgproc)
