<!-- lapfov_ros beside a camera driver and a UR driver (docs/ros.md):
       roslaunch lapfov_ros lapfov.launch config:=$PWD/configs/deploy.yaml \
         calibration:=$PWD/rig/calib.yaml
     `config` is a deploy YAML (every deploy flag; the node's own flags too), `calibration` the
     camera's calibration YAML (T_ee_cam; K comes from CameraInfo). -->
<launch>
  <arg name="config"/>
  <arg name="calibration"/>
  <arg name="mode" default="full"/>                 <!-- full | perception -->
  <arg name="image_topic" default="/camera/image_raw"/>
  <arg name="transport" default="raw"/>             <!-- raw | compressed -->
  <arg name="base_frame" default="base"/>
  <arg name="ee_frame" default="tool0"/>
  <arg name="out" default="$(env HOME)/lapfov_ros"/>
  <node name="lapfov_ros" pkg="lapfov_ros" type="lapfov_ros" output="screen" required="true"
        args="--config $(arg config) --calibration $(arg calibration) --mode $(arg mode)
              --image-topic $(arg image_topic) --transport $(arg transport)
              --base-frame $(arg base_frame) --ee-frame $(arg ee_frame) --out $(arg out)">
    <!-- The twist for the robot driver, e.g. a twist controller of ur_robot_driver. -->
    <remap from="~cmd_twist" to="/twist_controller/command_stamped"/>
  </node>
</launch>
