# Control layer: Eigen only (via core). No OpenCV, no IO.
lapfov_library(control
  SOURCES ur5.cpp servo.cpp orientation.cpp safety.cpp control_period.cpp
  PUBLIC_DEPS lapfov::core)
