set(DATA_SOURCES h5util.cpp sequence.cpp pair_sampler.cpp pose_import.cpp heatmap_io.cpp)
# The segmentation-folder reader is owned by the segmentation part.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/segmentation_folder.cpp)
  list(APPEND DATA_SOURCES segmentation_folder.cpp)
endif()
lapfov_library(data
  SOURCES ${DATA_SOURCES}
  PUBLIC_DEPS lapfov::core opencv_core
  PRIVATE_DEPS HDF5::HDF5 yaml-cpp opencv_imgcodecs opencv_videoio opencv_imgproc)
