# Deploy-side executables (SPEC §4, §9).
# servo_sim: geometric closed loop (UR5 kinematics + scope through a trocar + camera model + ideal
# tip measurement), no rendering; for tuning and testing the controller.
lapfov_executable(servo_sim SOURCES servo_sim.cpp
  DEPS lapfov::control lapfov::app nlohmann_json::nlohmann_json)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/deploy.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/deploy.cmake)
endif()
