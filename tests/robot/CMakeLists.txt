lapfov_test(test_robot
  SOURCES test_udp_bridge.cpp test_ur_realtime.cpp test_sim_robot.cpp test_latest_value.cpp
          test_dry_robot.cpp test_backend.cpp
  DEPS lapfov::robot Threads::Threads LABELS unit)
lapfov_malloc_guard_test(test_robot_malloc_guard SOURCES test_robot_malloc_guard.cpp
  DEPS lapfov::robot LABELS unit)
# deploy end to end (closed loop on the rendered phantom with ground-truth perception, bad input).
if(TARGET deploy)
  lapfov_test(test_deploy
    SOURCES test_deploy.cpp
    DEPS lapfov::data lapfov::robot nlohmann_json::nlohmann_json Threads::Threads opencv_imgcodecs
    LABELS integration)
  add_dependencies(test_deploy deploy)
endif()
