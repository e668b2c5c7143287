# RoboDepth executables: thin main()s over lapfov::perception. train_robodepth,
# eval_depth and robodepth_ensemble include no torch headers; warp_check uses the torch warping
# directly.
lapfov_executable(train_robodepth SOURCES ${CMAKE_CURRENT_LIST_DIR}/train_robodepth.cpp
  DEPS lapfov::perception lapfov::app)
lapfov_executable(eval_depth SOURCES ${CMAKE_CURRENT_LIST_DIR}/eval_depth.cpp
  DEPS lapfov::perception lapfov::app nlohmann_json::nlohmann_json opencv_imgcodecs)
lapfov_executable(warp_check SOURCES ${CMAKE_CURRENT_LIST_DIR}/warp_check.cpp
  DEPS lapfov::perception lapfov::app nlohmann_json::nlohmann_json opencv_imgcodecs)
lapfov_executable(robodepth_ensemble SOURCES ${CMAKE_CURRENT_LIST_DIR}/robodepth_ensemble.cpp
  DEPS lapfov::perception lapfov::app)
