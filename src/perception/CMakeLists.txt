# The perception layer: the tip segmenter (UNet11: network, loss, augmentation, training, metrics,
# tip point), RoboDepth (network, warping, photometric loss, training, metrics, inference, the
# cylinder baseline, ensembles), and what both share (model card and TorchScript I/O, checkpoint,
# input conversion).
set(SEG_SOURCES unet11.cpp seg_loss.cpp augment.cpp seg_train.cpp seg_infer.cpp seg_metrics.cpp
    tip.cpp)
set(DEPTH_SOURCES depth_net.cpp depth_metrics.cpp depth_predictor.cpp warp.cpp photometric.cpp
    robodepth_loss.cpp robodepth_train.cpp cylinder.cpp motion_scale.cpp depth_ensemble.cpp)
set(SHARED_SOURCES model_card.cpp model_io.cpp checkpoint.cpp preprocess.cpp)
lapfov_library(perception
  SOURCES ${SEG_SOURCES} ${DEPTH_SOURCES} ${SHARED_SOURCES}
  PUBLIC_DEPS lapfov::core lapfov::data ${TORCH_LIBRARIES} opencv_core opencv_imgproc
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
