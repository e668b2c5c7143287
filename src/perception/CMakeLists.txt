# The perception layer: the tip segmenter (UNet11: network, loss, augmentation, training, metrics,
# tip point), RoboDepth (network, warping, photometric loss, training, metrics, inference, the
# cylinder baseline, ensembles), and what both share (model card and TorchScript I/O, checkpoint,
# input conversion).
set(SEG_SOURCES unet11.cpp seg_loss.cpp augment.cpp seg_train.cpp seg_infer.cpp seg_metrics.cpp
    tip.cpp)
set(DEPTH_SOURCES depth_net.cpp depth_metrics.cpp depth_predictor.cpp warp.cpp photometric.cpp
    robodepth_loss.cpp robodepth_train.cpp cylinder.cpp motion_scale.cpp depth_ensemble.cpp)
set(SHARED_SOURCES model_card.cpp model_io.cpp checkpoint.cpp preprocess.cpp distributed.cpp
    inference.cpp)
lapfov_library(perception
  SOURCES ${SEG_SOURCES} ${DEPTH_SOURCES} ${SHARED_SOURCES}
  PUBLIC_DEPS lapfov::core lapfov::data ${TORCH_LIBRARIES} opencv_core opencv_imgproc
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
# Data-parallel training (distributed.cpp) runs on LibTorch's own c10d: ProcessGroupGloo needs the
# Gloo headers (Debian: libgloo-dev) and USE_C10D_GLOO. Without them the trainers train in one
# process and refuse WORLD_SIZE > 1, and the distributed tests skip, saying why. A CUDA LibTorch
# would add USE_C10D_NCCL here for distributed.cpp's ProcessGroupNCCL branch (Debian's has no CUDA).
find_package(Gloo CONFIG QUIET)
find_file(LAPFOV_C10D_GLOO_HEADER torch/csrc/distributed/c10d/ProcessGroupGloo.hpp
  PATHS ${TORCH_INCLUDE_DIRS} NO_DEFAULT_PATH)
if(Gloo_FOUND AND TARGET gloo AND LAPFOV_C10D_GLOO_HEADER)
  set_source_files_properties(distributed.cpp PROPERTIES
    COMPILE_DEFINITIONS "USE_C10D_GLOO;LAPFOV_HAVE_C10D_GLOO")
  target_link_libraries(lapfov_perception PRIVATE gloo)
  message(STATUS "lapfov: c10d Gloo found: data-parallel training enabled")
else()
  message(STATUS "lapfov: c10d Gloo not found (libgloo-dev): the trainers run in one process, "
                 "the distributed tests skip")
endif()
