lapfov_test(test_tools SOURCES test_import_sequence.cpp test_inspect_sequence.cpp
  test_check_docs.cpp test_ctest_under_load.cpp test_scratch.cpp
  DEPS lapfov::data opencv_imgcodecs opencv_imgproc HDF5::HDF5 LABELS integration)
add_dependencies(test_tools import_sequence synth_phantom inspect_sequence)
if(LAPFOV_WITH_TORCH AND TARGET lapfov::perception)
  target_compile_definitions(test_tools PRIVATE LAPFOV_TEST_IMPORT_SEG=1)  # --tool-seg-model
endif()
if(TARGET deploy AND TARGET servo_sim AND TARGET train_seg AND TARGET train_robodepth
   AND TARGET build_heatmap)  # every configs/*.yaml against its tool's flags
  lapfov_test(test_configs SOURCES test_configs.cpp LABELS integration)
  add_dependencies(test_configs deploy servo_sim train_seg train_robodepth build_heatmap)
endif()
if(TARGET deploy)  # configs/deploy_udp.yaml run from another folder
  target_compile_definitions(test_tools PRIVATE LAPFOV_TEST_DEPLOY=1)
  add_dependencies(test_tools deploy)
endif()
lapfov_test(test_import_segmentation SOURCES test_import_segmentation.cpp
  DEPS lapfov::data opencv_imgcodecs opencv_imgproc opencv_videoio nlohmann_json::nlohmann_json
  LABELS integration)
add_dependencies(test_import_segmentation import_segmentation)
lapfov_test(test_calibration_tools SOURCES test_calibration_tools.cpp
  DEPS lapfov::data LABELS integration)
add_dependencies(test_calibration_tools synth_board calibrate_camera calibrate_hand_eye)
