# RoboDepth part of the perception layer (issue 4): network, warping, photometric loss, training,
# metrics, inference wrapper and the classical cylinder baseline.
list(APPEND PERCEPTION_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/depth_net.cpp
  ${CMAKE_CURRENT_LIST_DIR}/depth_metrics.cpp
  ${CMAKE_CURRENT_LIST_DIR}/depth_predictor.cpp
  ${CMAKE_CURRENT_LIST_DIR}/warp.cpp
  ${CMAKE_CURRENT_LIST_DIR}/photometric.cpp
  ${CMAKE_CURRENT_LIST_DIR}/robodepth_loss.cpp
  ${CMAKE_CURRENT_LIST_DIR}/robodepth_train.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cylinder.cpp
  ${CMAKE_CURRENT_LIST_DIR}/motion_scale.cpp
  ${CMAKE_CURRENT_LIST_DIR}/depth_ensemble.cpp)
