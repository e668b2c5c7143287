# Shared executable plumbing (CLI + YAML config, plots, CSV). Used by executables and tools only;
# no library layer depends on it.
lapfov_library(app
  SOURCES cli.cpp plot.cpp csv.cpp
  PUBLIC_DEPS CLI11::CLI11
  PRIVATE_DEPS yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
