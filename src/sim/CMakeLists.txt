lapfov_library(sim
  SOURCES noise.cpp scene.cpp renderer.cpp scenario.cpp contact_sheet.cpp
  PUBLIC_DEPS lapfov::core opencv_core
  PRIVATE_DEPS opencv_imgproc)
