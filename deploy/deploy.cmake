# deploy (SPEC §9): perception + control threads, robot backends. The log/plot helpers are shared
# with servo_sim (same columns, same figure).
add_library(lapfov_servo_report STATIC servo_report.cpp)
target_link_libraries(lapfov_servo_report PUBLIC lapfov::core lapfov::app)
lapfov_warnings(lapfov_servo_report)
if(TARGET lapfov::perception AND TARGET lapfov::planning AND TARGET lapfov::robot)
  lapfov_executable(deploy SOURCES deploy.cpp
    DEPS lapfov::robot lapfov::control lapfov::perception lapfov::planning lapfov::sim
         lapfov::data lapfov_servo_report lapfov::app nlohmann_json::nlohmann_json
         opencv_videoio opencv_imgcodecs opencv_imgproc Threads::Threads)
endif()
