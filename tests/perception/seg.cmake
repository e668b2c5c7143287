# Tip segmentation tests.
lapfov_test(test_seg_loss SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_seg_loss.cpp
  DEPS lapfov::perception LABELS unit)
lapfov_test(test_seg_data SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_seg_data.cpp
  DEPS lapfov::perception opencv_imgcodecs LABELS unit)
lapfov_test(test_seg_model SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_seg_model.cpp
  DEPS lapfov::perception LABELS unit)
if(TARGET train_seg AND TARGET eval_seg)
  lapfov_test(test_seg_cli SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_seg_cli.cpp
    DEPS lapfov::perception opencv_imgcodecs LABELS integration)
  add_dependencies(test_seg_cli train_seg eval_seg)
endif()
