lapfov_executable(synth_phantom SOURCES synth_phantom.cpp
  DEPS lapfov::sim lapfov::data lapfov::app nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc Threads::Threads)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/import_sequence.cpp)
  lapfov_executable(import_sequence SOURCES import_sequence.cpp
    DEPS lapfov::data lapfov::app opencv_imgcodecs opencv_videoio opencv_imgproc)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/heatmap.cmake OPTIONAL)
lapfov_executable(inspect_sequence SOURCES inspect_sequence.cpp
  DEPS lapfov::data lapfov::app nlohmann_json::nlohmann_json)
