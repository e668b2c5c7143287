# Robot layer (SPEC §2): core + control only. POSIX sockets for the UR real-time interface and
# the UDP bridge; no OpenCV, no IO beyond the sockets it is told to open.
lapfov_library(robot
  SOURCES backend.cpp sim_robot.cpp dry_robot.cpp ur_realtime.cpp udp_bridge.cpp socket_util.cpp
  PUBLIC_DEPS lapfov::core lapfov::control)
