lapfov_library(data
  SOURCES h5util.cpp sequence.cpp sequence_recorder.cpp pair_sampler.cpp pose_import.cpp heatmap_io.cpp
    segmentation_folder.cpp frame_source.cpp pushed_camera.cpp calibration.cpp segmentation_import.cpp
    xml.cpp
  PUBLIC_DEPS lapfov::core opencv_core
  PRIVATE_DEPS HDF5::HDF5 yaml-cpp nlohmann_json::nlohmann_json opencv_imgcodecs opencv_videoio opencv_imgproc
    opencv_calib3d opencv_aruco Threads::Threads)
