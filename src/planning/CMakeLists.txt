# Planning layer (SPEC §2: core + OpenCV): heatmap density fit, tip tracking for the builder
# (CSRT from opencv_contrib's tracking module), the optimal view generator, target depth.
lapfov_library(planning
  SOURCES heatmap.cpp tip_track.cpp view_generator.cpp field_stop.cpp
  PUBLIC_DEPS lapfov::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_tracking opencv_video)
# The reward loop takes a sqrt per pixel; without errno handling GCC vectorises it.
target_compile_options(lapfov_planning PRIVATE -fno-math-errno)
