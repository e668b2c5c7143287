# deploy as the paper's perception node: tip pixel, depth and target go to a ROS-side controller
# over UDP (packet layout: docs/formats.md, include/lapfov/robot/udp_bridge.hpp). The robot is not
# driven from here; the controller's commands are computed and logged only (dry).
source: hdf5
input: ../data/phantom_test.h5   # relative to this file; the README's synthetic-data step makes it
backend: udp
udp_host: 127.0.0.1
udp_port: 5005
perception: models
