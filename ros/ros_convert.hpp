#pragma once
// ROS 1 messages <-> lapfov types, shared by lapfov_ros and import_rosbag: images (raw through
// cv_bridge, compressed through OpenCV's decoder) to RGB, transforms and poses to 4x4 matrices,
// CameraInfo to the pinhole camera and its distortion.
#include <string>
#include <vector>

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <opencv2/core.hpp>

#include "lapfov/core/camera.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::ros1 {

/// A raw image (rgb8, bgr8, rgba8, bgra8, mono8 and the other cv_bridge encodings) as CV_8UC3 RGB.
/// Throws data::DataError naming `what` and the encoding when it cannot be converted.
cv::Mat image_to_rgb(const sensor_msgs::Image& msg, const std::string& what);
/// A 32FC1 (metres) or 16UC1 (millimetres) depth image as CV_32FC1 metres.
cv::Mat depth_to_m(const sensor_msgs::Image& msg, const std::string& what);
/// A compressed image (jpeg / png) as CV_8UC3 RGB. Throws data::DataError when it does not decode.
cv::Mat compressed_to_rgb(const sensor_msgs::CompressedImage& msg, const std::string& what);

/// A pose as a rigid transform. Throws data::DataError on a non-finite component or a rotation
/// that is no unit quaternion (squared norm off 1 by more than 0.01, tf2's tolerance): a zero
/// quaternion would otherwise become the identity and NaN a NaN pose, silently.
core::Mat4 to_mat4(const geometry_msgs::Transform& t);
core::Mat4 to_mat4(const geometry_msgs::Pose& p);
geometry_msgs::Transform to_transform(const core::Mat4& T);

/// The camera of a CameraInfo: K and the image size; `dist` (may be null) gets D (empty when all
/// zero). Throws data::DataError naming `what` on a zero size or a K that is no pinhole matrix.
core::PinholeCamera camera_from_info(const sensor_msgs::CameraInfo& info, const std::string& what,
                                     std::vector<double>* dist = nullptr);

}  // namespace lapfov::ros1
