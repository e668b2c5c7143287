# deploy as the paper's perception node: tip pixel, depth and target go to a ROS-side controller
# over UDP (packet layout: include/lapfov/robot/udp_bridge.hpp, docs/deploy.md). The robot is not
# driven from here; the controller's commands are computed and logged only (dry).
source: hdf5
input: data/phantom_test.h5
backend: udp
udp_host: 127.0.0.1
udp_port: 5005
perception: models
