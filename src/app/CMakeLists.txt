# Shared executable plumbing (CLI + YAML config, plots, CSV). Used by executables and tools only;
# no library layer depends on it.
lapfov_library(app
  SOURCES cli.cpp plot.cpp csv.cpp
  PUBLIC_DEPS CLI11::CLI11
  PRIVATE_DEPS yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
# Relative defaults of input paths (weights/..., configs/...) resolve against the repository unless
# $LAPFOV_DATA_DIR names another data folder (lapfov::app::data_dir).
target_compile_definitions(lapfov_app PRIVATE LAPFOV_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}")
