#pragma once
// Tiny synthetic scenes with exact geometry for the RoboDepth tests: a textured plane z = z0 in
// the base frame seen by pinhole cameras at known poses, and a cylinder (the tool shaft).
#include <cmath>

#include <torch/torch.h>
#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "lapfov/core/se3.hpp"

namespace lapfov::perception::testing {

/// The camera and plane the warp and motion-scale tests share: 96x64 px, f = 80 px, the plane
/// 10 cm in front of the identity pose.
constexpr int kW = 96, kH = 64;
constexpr double kF = 80.0, kZ0 = 0.10;

inline Eigen::Matrix3d test_K(int width, int height, double f) {
  Eigen::Matrix3d K;
  K << f, 0, (width - 1) / 2.0, 0, f, (height - 1) / 2.0, 0, 0, 1;
  return K;
}

/// Smooth texture on the plane (wavelengths 9-20 mm, several pixels per period so bilinear sampling
/// is accurate): [0,1] per channel.
inline Eigen::Vector3d plane_texture(double x, double y) {
  constexpr double kPi = 3.14159265358979323846;
  Eigen::Vector3d c;
  for (int ch = 0; ch < 3; ++ch) {
    const double ph = 1.3 * ch;
    c[ch] = 0.5 + 0.2 * std::sin(2 * kPi * x / 0.011 + ph) * std::cos(2 * kPi * y / 0.009 - ph) +
            0.15 * std::sin(2 * kPi * (x + 0.7 * y) / 0.02 + 2 * ph) +
            0.08 * std::cos(2 * kPi * (0.4 * x - y) / 0.013 + ph);
  }
  return c;
}

struct PlaneView {
  torch::Tensor image;  ///< [3,H,W]
  torch::Tensor depth;  ///< [1,H,W] z-depth [m]
};

/// Renders the plane z_base = z0 from a camera at T_base_cam (the plane must be in front).
inline PlaneView render_plane(const Eigen::Matrix4d& T_base_cam, const Eigen::Matrix3d& K,
                              int width, int height, double z0, double texture_scale = 1.0) {
  PlaneView v;
  v.image = torch::zeros({3, height, width});
  v.depth = torch::zeros({1, height, width});
  auto im = v.image.accessor<float, 3>();
  auto de = v.depth.accessor<float, 3>();
  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Matrix3d R = T_base_cam.topLeftCorner<3, 3>();
  const Eigen::Vector3d o = T_base_cam.topRightCorner<3, 1>();
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const Eigen::Vector3d ray = Kinv * Eigen::Vector3d(c, r, 1.0);  // z = 1 in camera
      const Eigen::Vector3d d = R * ray;
      const double s = (z0 - o.z()) / d.z();
      const Eigen::Vector3d X = o + s * d;
      const Eigen::Vector3d col = plane_texture(X.x() / texture_scale, X.y() / texture_scale);
      for (int ch = 0; ch < 3; ++ch) im[ch][r][c] = static_cast<float>(col[ch]);
      de[0][r][c] = static_cast<float>(s);
    }
  return v;
}

/// A small camera motion: translation [m] plus a rotation of `angle` rad about `axis`.
inline Eigen::Matrix4d camera_motion(const Eigen::Vector3d& t, const Eigen::Vector3d& axis,
                                     double angle) {
  return core::make_transform(Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(), t);
}

}  // namespace lapfov::perception::testing
