lapfov_test(test_planning
  SOURCES test_heatmap.cpp test_view_generator.cpp test_tip_track.cpp
  DEPS lapfov::planning opencv_imgproc)
lapfov_malloc_guard_test(test_view_alloc SOURCES test_view_alloc.cpp DEPS lapfov::planning)
lapfov_test(test_heatmap_io SOURCES test_heatmap_io.cpp DEPS lapfov::data HDF5::HDF5)
# The builder end to end (needs the perception layer for the segmenter).
if(LAPFOV_WITH_TORCH)
  lapfov_test(test_build_heatmap SOURCES test_build_heatmap.cpp
    DEPS lapfov::perception lapfov::planning lapfov::data opencv_videoio opencv_imgproc opencv_imgcodecs
    nlohmann_json::nlohmann_json
    LABELS integration)
  add_dependencies(test_build_heatmap build_heatmap)
endif()
lapfov_test(test_field_stop SOURCES test_field_stop.cpp
  DEPS lapfov::planning opencv_imgproc opencv_imgcodecs opencv_videoio)
