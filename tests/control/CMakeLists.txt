lapfov_test(test_control
  SOURCES test_ur5.cpp test_servo.cpp test_orientation.cpp
          test_safety.cpp test_control_period.cpp
  DEPS lapfov::control LABELS unit)
lapfov_malloc_guard_test(test_control_malloc_guard SOURCES test_malloc_guard.cpp
  DEPS lapfov::control LABELS unit)
# End-to-end: runs the servo_sim binary (relocate and the spiral side by side, ~5 s); servo_sim
# is built with LibTorch only (deploy/CMakeLists.txt).
if(TARGET servo_sim)
  lapfov_test(test_servo_sim
    SOURCES test_servo_sim.cpp
    DEPS nlohmann_json::nlohmann_json LABELS integration)
  add_dependencies(test_servo_sim servo_sim)
endif()
