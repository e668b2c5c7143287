# deploy (SPEC §9): perception + control threads, robot backends. lapfov_servo_report (log columns,
# Fig. 7 figure; defined in CMakeLists.txt) is shared with servo_sim.
if(TARGET lapfov::perception AND TARGET lapfov::planning AND TARGET lapfov::robot)
  lapfov_executable(deploy SOURCES deploy.cpp
    DEPS lapfov::robot lapfov::control lapfov::perception lapfov::planning lapfov::sim
         lapfov::data lapfov_servo_report lapfov::app nlohmann_json::nlohmann_json
         opencv_videoio opencv_imgcodecs opencv_imgproc Threads::Threads)
endif()
