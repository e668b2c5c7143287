lapfov_test(test_core SOURCES core/test_se3.cpp core/test_enum_names.cpp core/test_rcm.cpp
  DEPS lapfov::core)
# Every folder is listed: a missing one is a CMake error, never a silently smaller suite.
foreach(sub app data sim control robot planning tools fuzz)
  add_subdirectory(${sub})
endforeach()
if(LAPFOV_WITH_TORCH)
  add_subdirectory(perception)
  add_subdirectory(runtime)
endif()
add_subdirectory(ros)  # the ROS 1 front end, or one test saying it is skipped
