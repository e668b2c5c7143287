# Debian 12's ROS 1 (roscpp 1.15, rosbag, tf2_ros, cv_bridge; scripts/install_deps.sh installs
# them). Debian ships pkg-config files for the C++ libraries; rosbag_storage's names `pluginlib`,
# which Debian packages with ament CMake files only, so rosbag's headers and libraries are found
# by hand (its headers include pluginlib, class_loader, rcpputils, rcutils and ament_index_cpp,
# each under its own folder of /usr/include).
#
# Result: Ros1_FOUND and the INTERFACE target Ros1::ros1 (roscpp, tf2_ros, cv_bridge, rosbag and
# the message headers); Ros1_MISSING names what was not found.
find_package(PkgConfig QUIET)
set(Ros1_FOUND FALSE)
set(Ros1_MISSING "")
if(PKG_CONFIG_FOUND)
  pkg_check_modules(ROS1_PC QUIET IMPORTED_TARGET roscpp tf2_ros cv_bridge sensor_msgs
                    geometry_msgs diagnostic_msgs tf2_msgs roslz4)
endif()
if(NOT ROS1_PC_FOUND)
  list(APPEND Ros1_MISSING
       "pkg-config: roscpp tf2_ros cv_bridge sensor_msgs geometry_msgs diagnostic_msgs tf2_msgs roslz4")
endif()
# What a find_path/find_library call left in <var>: appended to <list> when found, else <name> to
# Ros1_MISSING.
macro(_ros1_take var list name)
  if(${var})
    list(APPEND ${list} "${${var}}")
  else()
    list(APPEND Ros1_MISSING "${name}")
  endif()
endmacro()
set(_ros1_incs "")
foreach(_h rosbag/bag.h pluginlib/class_loader.hpp class_loader/class_loader.hpp
           rcpputils/shared_library.hpp rcutils/types.h
           ament_index_cpp/get_package_prefix.hpp)
  string(MAKE_C_IDENTIFIER "${_h}" _id)
  get_filename_component(_pkg "${_h}" DIRECTORY)
  find_path(ROS1_INC_${_id} NAMES "${_h}" PATH_SUFFIXES "${_pkg}")
  _ros1_take(ROS1_INC_${_id} _ros1_incs "${_h}")
endforeach()
set(_ros1_libs "")
foreach(_l rosbag rosbag_storage class_loader console_bridge)
  find_library(ROS1_LIB_${_l} NAMES ${_l})
  _ros1_take(ROS1_LIB_${_l} _ros1_libs "lib${_l}")
endforeach()
if(Ros1_MISSING STREQUAL "")
  set(Ros1_FOUND TRUE)
  if(NOT TARGET Ros1::ros1)
    add_library(Ros1::ros1 INTERFACE IMPORTED)
    list(REMOVE_DUPLICATES _ros1_incs)
    # SYSTEM: ROS's headers are not warning-clean under -Wall -Wextra.
    target_include_directories(Ros1::ros1 SYSTEM INTERFACE ${_ros1_incs})
    target_link_libraries(Ros1::ros1 INTERFACE PkgConfig::ROS1_PC ${_ros1_libs})
  endif()
endif()
