# Training/evaluation executables, per part (seg.cmake: segmentation, depth.cmake: RoboDepth).
if(LAPFOV_WITH_TORCH)
  foreach(part seg depth)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake)
      include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake)
    endif()
  endforeach()
endif()
