# RoboDepth tests.
lapfov_test(test_depth_warp SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_depth_warp.cpp
  DEPS lapfov::perception LABELS unit)
lapfov_test(test_motion_scale SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_motion_scale.cpp
  DEPS lapfov::perception LABELS unit)
lapfov_test(test_depth_net SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_depth_net.cpp
  DEPS lapfov::perception LABELS unit)
lapfov_test(test_depth_ensemble SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_depth_ensemble.cpp
  DEPS lapfov::perception nlohmann_json::nlohmann_json LABELS unit)
lapfov_test(test_depth_metrics SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_depth_metrics.cpp
  DEPS lapfov::perception nlohmann_json::nlohmann_json HDF5::HDF5 LABELS unit)
if(TARGET train_robodepth AND TARGET eval_depth AND TARGET warp_check AND TARGET robodepth_ensemble)
  lapfov_test(test_depth_cli SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_depth_cli.cpp
    DEPS lapfov::perception nlohmann_json::nlohmann_json LABELS integration)
  add_dependencies(test_depth_cli train_robodepth eval_depth warp_check robodepth_ensemble)
endif()
