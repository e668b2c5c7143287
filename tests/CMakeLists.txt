lapfov_test(test_core SOURCES core/test_se3.cpp core/test_enum_names.cpp core/test_rcm.cpp
  DEPS lapfov::core)
# Every folder is listed: a missing one is a CMake error, never a silently smaller suite.
foreach(sub app data sim control robot planning tools fuzz)
  add_subdirectory(${sub})
endforeach()
if(LAPFOV_WITH_TORCH)
  add_subdirectory(perception)
  add_subdirectory(runtime)
else()
  # ctest lists the part left out as skipped, as for ROS below.
  add_test(NAME torch_skipped
           COMMAND ${CMAKE_COMMAND} -E echo
                   "skipped: configured with -DLAPFOV_WITH_TORCH=OFF (perception, runtime, deploy and the trainers' tests not built)")
  set_tests_properties(torch_skipped PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:" LABELS unit)
endif()
add_subdirectory(ros)  # the ROS 1 front end, or one test saying it is skipped
