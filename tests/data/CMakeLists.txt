lapfov_test(test_data SOURCES test_sequence.cpp test_sequence_recorder.cpp DEPS lapfov::data HDF5::HDF5)
lapfov_test(test_frame_source SOURCES test_frame_source.cpp
  DEPS lapfov::data HDF5::HDF5 opencv_videoio opencv_imgcodecs opencv_imgproc)
lapfov_test(test_segmentation_import SOURCES test_segmentation_import.cpp
  DEPS lapfov::data opencv_imgcodecs opencv_imgproc)
lapfov_test(test_calibration SOURCES test_calibration.cpp
  DEPS lapfov::data lapfov::sim opencv_aruco)
