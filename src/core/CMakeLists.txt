lapfov_library(core
  SOURCES se3.cpp camera.cpp linalg.cpp progress.cpp calibration_board.cpp rcm.cpp
  PUBLIC_DEPS Eigen3::Eigen)
