lapfov_library(sim
  SOURCES noise.cpp scene.cpp renderer.cpp scenario.cpp contact_sheet.cpp tool_script.cpp
          phantom_scene.cpp tip_sensor.cpp board_scene.cpp
  PUBLIC_DEPS lapfov::core lapfov::control opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_aruco)
