<?xml version="1.0"?>
<!-- Lets rospack / roslaunch find lapfov_ros (docs/ros.md): ROS_PACKAGE_PATH=<repo>/ros and the
     built executable linked into this folder. lapfov builds with CMake, not catkin. -->
<package format="2">
  <name>lapfov_ros</name>
  <version>0.1.0</version>
  <description>lapfov's deploy pipeline as a ROS 1 node, and import_rosbag</description>
  <maintainer email="lapfov@example.org">lapfov</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>roscpp</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
</package>
