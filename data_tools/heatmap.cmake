# build_heatmap: needs the segmenter, so only with LibTorch. CSRT comes from
# opencv_contrib's tracking module, linked through lapfov::planning.
if(LAPFOV_WITH_TORCH AND TARGET lapfov::perception)
  lapfov_executable(build_heatmap SOURCES ${CMAKE_CURRENT_LIST_DIR}/build_heatmap.cpp
    DEPS lapfov::perception lapfov::planning lapfov::data lapfov::app nlohmann_json::nlohmann_json
    opencv_imgcodecs opencv_imgproc)
endif()
