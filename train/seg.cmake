# Tip segmentation executables: thin main()s over lapfov::perception (no torch headers).
lapfov_executable(train_seg SOURCES ${CMAKE_CURRENT_LIST_DIR}/train_seg.cpp
  DEPS lapfov::perception lapfov::app nlohmann_json::nlohmann_json)
lapfov_executable(eval_seg SOURCES ${CMAKE_CURRENT_LIST_DIR}/eval_seg.cpp
  DEPS lapfov::perception lapfov::app nlohmann_json::nlohmann_json opencv_imgcodecs)
