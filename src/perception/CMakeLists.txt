# The perception layer is assembled from per-part source lists so the segmentation and depth
# parts can grow independently: seg.cmake and depth.cmake each append to PERCEPTION_SOURCES.
# The checkpoint and the input conversion are shared by both trainers and both models.
set(PERCEPTION_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/preprocess.cpp)
include(${CMAKE_CURRENT_SOURCE_DIR}/seg.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/depth.cmake)
lapfov_library(perception
  SOURCES ${PERCEPTION_SOURCES}
  PUBLIC_DEPS lapfov::core lapfov::data ${TORCH_LIBRARIES} opencv_core opencv_imgproc
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
