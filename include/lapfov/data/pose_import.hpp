#pragma once
// Importing a lab's own recordings: pose CSV + calibration YAML (+ images or a video) -> an HDF5
// sequence. The files are handed in by the caller (import_sequence).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lapfov/data/errors.hpp"

namespace lapfov::data {

struct TimedPose {
  double t_s = 0.0;
  Eigen::Matrix4d T_base_ee = Eigen::Matrix4d::Identity();
};

/// Reads a pose log. Each non-empty line is one of
///   t,x,y,z,qx,qy,qz,qw          (8 values; quaternion normalised, |q| must be near 1)
///   m00,m01,...,m33              (16 values, row-major 4x4; t = row index * default_dt_s)
///   t,m00,...,m33                (17 values)
/// A first line that is not numeric is taken as a header. Translations are in metres.
/// Throws DataError naming the file and line for malformed, non-finite or non-rigid rows.
std::vector<TimedPose> read_pose_csv(const std::string& path, double default_dt_s = 1.0 / 30.0);

struct Calibration {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::vector<double> dist;
  Eigen::Matrix4d T_ee_cam = Eigen::Matrix4d::Identity();
};

/// Reads `K` (3x3 nested list, or 9 values row-major), optional `dist` (list) and `T_ee_cam`
/// (4x4 nested list or 16 values) from YAML. Throws DataError naming file and field.
Calibration read_calibration_yaml(const std::string& path);

/// Image files (png, jpg, jpeg, bmp, tif) in a folder, sorted by name. Throws if none.
std::vector<std::string> list_images(const std::string& dir);

}  // namespace lapfov::data
