# The ROS 1 front end (docs/ros.md): lapfov_ros, a node around runtime::Deployment, and
# import_rosbag, a bag -> lapfov.sequence/1. Built when Debian's ROS 1 is found (cmake/FindRos1).
if(NOT Ros1_FOUND OR NOT TARGET lapfov_deploy_options)
  if(LAPFOV_WITH_ROS AND NOT Ros1_FOUND)
    message(STATUS "ROS 1 not found (${Ros1_MISSING}): lapfov_ros and import_rosbag not built "
                   "(scripts/install_deps.sh installs Debian's ROS 1)")
  endif()
  return()
endif()
message(STATUS "ROS 1 found: building lapfov_ros and import_rosbag")
add_library(lapfov_ros1 STATIC ros_convert.cpp bag_import.cpp)
target_include_directories(lapfov_ros1 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lapfov_ros1 PUBLIC lapfov::runtime lapfov::data lapfov::control Ros1::ros1
                                         opencv_imgcodecs opencv_imgproc)
lapfov_warnings(lapfov_ros1)
lapfov_executable(import_rosbag SOURCES import_rosbag.cpp DEPS lapfov_ros1 lapfov::app)
lapfov_executable(lapfov_ros SOURCES lapfov_ros.cpp
  DEPS lapfov_ros1 lapfov_deploy_options lapfov::app nlohmann_json::nlohmann_json)
