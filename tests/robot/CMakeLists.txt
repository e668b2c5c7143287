lapfov_test(test_robot
  SOURCES test_udp_bridge.cpp test_ur_realtime.cpp test_sim_robot.cpp test_latest_value.cpp
          test_dry_robot.cpp
  DEPS lapfov::robot Threads::Threads LABELS unit)
# Separate executable: it interposes malloc/operator new for the whole process (not built under
# a sanitizer, which does the same: cmake/LapfovHelpers.cmake).
if(NOT LAPFOV_SANITIZED)
  lapfov_test(test_robot_malloc_guard
    SOURCES test_robot_malloc_guard.cpp
    DEPS lapfov::robot LABELS unit)
endif()
# deploy end to end (closed loop on the rendered phantom with ground-truth perception, bad input).
if(TARGET deploy)
  lapfov_test(test_deploy
    SOURCES test_deploy.cpp
    DEPS lapfov::data lapfov::robot nlohmann_json::nlohmann_json Threads::Threads
    LABELS integration)
  add_dependencies(test_deploy deploy)
endif()
