# Tip segmentation (issue 3): network, loss, augmentation, training, metrics, tip point, export.
# model_card/model_io are shared with the depth part.
list(APPEND PERCEPTION_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/unet11.cpp
  ${CMAKE_CURRENT_LIST_DIR}/seg_loss.cpp
  ${CMAKE_CURRENT_LIST_DIR}/augment.cpp
  ${CMAKE_CURRENT_LIST_DIR}/seg_train.cpp
  ${CMAKE_CURRENT_LIST_DIR}/seg_infer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/seg_metrics.cpp
  ${CMAKE_CURRENT_LIST_DIR}/tip.cpp
  ${CMAKE_CURRENT_LIST_DIR}/model_card.cpp
  ${CMAKE_CURRENT_LIST_DIR}/model_io.cpp)
