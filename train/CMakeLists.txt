# Training/evaluation executables, per part (seg.cmake: segmentation, depth.cmake: RoboDepth).
if(LAPFOV_WITH_TORCH)
  include(${CMAKE_CURRENT_SOURCE_DIR}/seg.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/depth.cmake)
endif()
