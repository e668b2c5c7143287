#include "lapfov/core/camera.hpp"

#include <cmath>

namespace lapfov::core {

PinholeCamera PinholeCamera::from_hfov(int width, int height, double hfov_rad) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 0.5 * width / std::tan(0.5 * hfov_rad);
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  return c;
}

PinholeCamera PinholeCamera::from_K(const Eigen::Matrix3d& K, int width, int height) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = K(0, 0);
  c.fy = K(1, 1);
  c.cx = K(0, 2);
  c.cy = K(1, 2);
  return c;
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = fx;
  K(1, 1) = fy;
  K(0, 2) = cx;
  K(1, 2) = cy;
  return K;
}

bool PinholeCamera::has_distortion() const {
  for (double d : dist)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d PinholeCamera::distort(const Eigen::Vector2d& xn) const {
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Vector2d PinholeCamera::undistort(const Eigen::Vector2d& xd) const {
  if (!has_distortion()) return xd;
  Eigen::Vector2d x = xd;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d err = distort(x) - xd;
    x -= err;
    if (err.squaredNorm() < 1e-24) break;
  }
  return x;
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const Eigen::Vector3d& p_cam) const {
  if (!(p_cam.z() > 0.0)) return std::nullopt;
  Eigen::Vector2d xn(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
  if (has_distortion()) xn = distort(xn);
  return Eigen::Vector2d(fx * xn.x() + cx, fy * xn.y() + cy);
}

Eigen::Vector3d PinholeCamera::backproject(const Eigen::Vector2d& uv, double depth_m) const {
  Eigen::Vector2d xd((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  const Eigen::Vector2d xn = undistort(xd);
  return {xn.x() * depth_m, xn.y() * depth_m, depth_m};
}

}  // namespace lapfov::core
