#pragma once
// Pinhole camera in the OpenCV optical convention (x right, y down, z forward), with the
// OpenCV radial-tangential distortion model (k1, k2, p1, p2, k3).
#include <array>
#include <optional>

#include <Eigen/Core>

namespace lapfov::core {

struct PinholeCamera {
  int width = 320;                ///< image width [px]
  int height = 256;               ///< image height [px]
  double fx = 300.0, fy = 300.0;  ///< focal lengths [px]
  double cx = 160.0, cy = 128.0;  ///< principal point [px]
  /// OpenCV order k1, k2, p1, p2, k3; all zero = no distortion.
  std::array<double, 5> dist{0.0, 0.0, 0.0, 0.0, 0.0};

  /// Camera with the given horizontal field of view [rad], square pixels, centred principal point.
  static PinholeCamera from_hfov(int width, int height, double hfov_rad);
  /// Camera from a 3x3 intrinsic matrix.
  static PinholeCamera from_K(const Eigen::Matrix3d& K, int width, int height);

  Eigen::Matrix3d K() const;
  bool has_distortion() const;

  /// Pixel of a point in the camera frame; nullopt when z <= 0. Distortion applied.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_cam) const;
  /// Point in the camera frame at z-depth `depth_m` seen at pixel uv (undistorts first).
  Eigen::Vector3d backproject(const Eigen::Vector2d& uv, double depth_m) const;

  /// Normalised coordinates -> distorted normalised coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& xn) const;
  /// Inverse of distort(), by fixed-point iteration (as cv::undistortPoints).
  Eigen::Vector2d undistort(const Eigen::Vector2d& xd) const;

  bool in_image(const Eigen::Vector2d& uv, double margin_px = 0.0) const {
    return uv.x() >= margin_px && uv.y() >= margin_px && uv.x() <= width - 1 - margin_px &&
           uv.y() <= height - 1 - margin_px;
  }
};

}  // namespace lapfov::core
