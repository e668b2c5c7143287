# Deploy-side executables (SPEC §4, §9), thin CLIs over the runtime layer.
# servo_report: the controller / motion / safety flags both loops take and the Fig. 7 figure.
add_library(lapfov_servo_report STATIC servo_report.cpp)
target_link_libraries(lapfov_servo_report PUBLIC lapfov::core lapfov::control lapfov::sim
                                                 lapfov::app)
lapfov_warnings(lapfov_servo_report)
if(TARGET lapfov::runtime)
  # servo_sim: geometric closed loop (UR5 kinematics + scope through a trocar + camera model +
  # ideal tip measurement), no rendering; for tuning and testing the controller.
  lapfov_executable(servo_sim SOURCES servo_sim.cpp
    DEPS lapfov::runtime lapfov::control lapfov::app lapfov_servo_report
         nlohmann_json::nlohmann_json)
  # deploy's flags, typed: deploy and the ROS node (ros/) read the same YAML files.
  add_library(lapfov_deploy_options STATIC deploy_options.cpp)
  target_link_libraries(lapfov_deploy_options PUBLIC lapfov::runtime lapfov_servo_report
                                                     lapfov::app)
  target_include_directories(lapfov_deploy_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  lapfov_warnings(lapfov_deploy_options)
  # deploy (SPEC §9): perception + control threads, robot backends.
  lapfov_executable(deploy SOURCES deploy.cpp
    DEPS lapfov::runtime lapfov_deploy_options lapfov_servo_report lapfov::app
         nlohmann_json::nlohmann_json opencv_imgcodecs)
  # record_sequence (SPEC §4): pose-logged recording on the robot (runtime::Recorder).
  lapfov_executable(record_sequence SOURCES record_sequence.cpp
    DEPS lapfov::runtime lapfov_servo_report lapfov::app nlohmann_json::nlohmann_json)
endif()
