lapfov_test(test_control
  SOURCES test_ur5.cpp test_servo.cpp test_orientation.cpp
          test_safety.cpp
  DEPS lapfov::control LABELS unit)
# Separate executable: it interposes malloc/operator new for the whole process.
lapfov_test(test_control_malloc_guard
  SOURCES test_malloc_guard.cpp
  DEPS lapfov::control LABELS unit)
