# The ROS 1 front end with the real middleware (a master per test process, rosbag C++ and
# Debian's python3-rosbag). Without Debian's ROS 1 the tests are not built and one test says so:
# ctest lists it as skipped ("skipped: ROS 1 packages not found").
if(TARGET lapfov_ros AND TARGET import_rosbag)
  lapfov_test(test_ros SOURCES test_ros.cpp
    DEPS lapfov_ros1 lapfov::runtime nlohmann_json::nlohmann_json Threads::Threads
    LABELS integration)
  add_dependencies(test_ros lapfov_ros import_rosbag deploy warp_check synth_phantom)
else()
  if(NOT LAPFOV_WITH_ROS)
    set(_why "configured with -DLAPFOV_WITH_ROS=OFF")
  else()
    set(_why "missing: ${Ros1_MISSING}; scripts/install_deps.sh installs them")
  endif()
  add_test(NAME ros_skipped
           COMMAND ${CMAKE_COMMAND} -E echo "skipped: ROS 1 packages not found (${_why})")
  set_tests_properties(ros_skipped PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:" LABELS integration)
endif()
