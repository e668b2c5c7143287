# Deploy-side executables (SPEC §4, §9).
# servo_sim: geometric closed loop (UR5 kinematics + scope through a trocar + camera model + ideal
# tip measurement), no rendering; for tuning and testing the controller.
# servo_report: per-tick log columns, the Fig. 7 figure and statistics shared with deploy.
add_library(lapfov_servo_report STATIC servo_report.cpp)
target_link_libraries(lapfov_servo_report PUBLIC lapfov::core lapfov::control lapfov::app)
lapfov_warnings(lapfov_servo_report)
lapfov_executable(servo_sim SOURCES servo_sim.cpp
  DEPS lapfov::control lapfov::app lapfov_servo_report nlohmann_json::nlohmann_json)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/deploy.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/deploy.cmake)
endif()
