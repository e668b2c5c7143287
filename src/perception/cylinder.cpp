#include "lapfov/perception/cylinder.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

namespace lapfov::perception {

void CylinderOptions::validate() const {
  if (!(shaft_radius_m > 0.0))
    throw std::invalid_argument("CylinderOptions.shaft_radius_m must be > 0");
  if (tip_exclusion_px < 0.0 || border_margin_px < 0.0)
    throw std::invalid_argument("CylinderOptions: exclusion margins must be >= 0");
  if (!(min_normal_alignment >= 0.0 && min_normal_alignment <= 1.0))
    throw std::invalid_argument("CylinderOptions.min_normal_alignment must be in [0, 1]");
  if (min_points_per_side < 2)
    throw std::invalid_argument("CylinderOptions.min_points_per_side must be >= 2");
}

bool cylinder_from_contour_lines(const cv::Vec3d& line1_px, const cv::Vec3d& line2_px,
                                 const cv::Point2d& inside_px, const Eigen::Matrix3d& K,
                                 double radius_m, Eigen::Vector3d* axis_dir_cam,
                                 Eigen::Vector3d* axis_point_cam) {
  // A pixel line l (l^T p = 0) back-projects to the plane through the centre with normal K^T l.
  const Eigen::Vector3d inside_ray = K.inverse() * Eigen::Vector3d(inside_px.x, inside_px.y, 1.0);
  auto plane = [&](const cv::Vec3d& l) {
    Eigen::Vector3d n = K.transpose() * Eigen::Vector3d(l[0], l[1], l[2]);
    n.normalize();
    if (n.dot(inside_ray) < 0) n = -n;  // orient towards the tool
    return n;
  };
  const Eigen::Vector3d n1 = plane(line1_px), n2 = plane(line2_px);
  Eigen::Vector3d d = n1.cross(n2);
  if (d.norm() < 1e-9) return false;  // the two planes coincide: degenerate view
  d.normalize();
  // P0 = a n1 + b n2 with n1.P0 = r, n2.P0 = r (tangent planes at distance r from the axis).
  Eigen::Matrix2d G;
  G << 1.0, n1.dot(n2), n1.dot(n2), 1.0;
  const Eigen::Vector2d ab = G.ldlt().solve(Eigen::Vector2d(radius_m, radius_m));
  const Eigen::Vector3d P0 = ab(0) * n1 + ab(1) * n2;
  if (!P0.allFinite() || P0.z() <= 0.0) return false;
  *axis_dir_cam = d;
  *axis_point_cam = P0;
  return true;
}

double ray_cylinder_depth(const cv::Point2d& uv, const Eigen::Matrix3d& K, const Eigen::Vector3d& d,
                          const Eigen::Vector3d& P0, double radius_m) {
  // Points t*x (x with z = 1) at distance r from the axis: |t (x × d) - (P0 × d)|^2 = r^2.
  const Eigen::Vector3d x = K.inverse() * Eigen::Vector3d(uv.x, uv.y, 1.0);
  const Eigen::Vector3d a = x.cross(d), b = P0.cross(d);
  const double A = a.squaredNorm(), Bh = a.dot(b), C = b.squaredNorm() - radius_m * radius_m;
  if (A < 1e-15) return P0.z();  // ray parallel to the axis
  const double disc = Bh * Bh - A * C;
  if (disc < 0.0) return Bh / A;  // miss: closest approach
  const double t0 = (Bh - std::sqrt(disc)) / A;
  return t0 > 0.0 ? t0 : (Bh + std::sqrt(disc)) / A;
}

CylinderFit estimate_tool_cylinder(const cv::Mat& tool_mask, const cv::Mat& tip_mask,
                                   const Eigen::Matrix3d& K, const CylinderOptions& options) {
  options.validate();
  if (tool_mask.type() != CV_8UC1 || tip_mask.type() != CV_8UC1 ||
      tool_mask.size() != tip_mask.size())
    throw std::invalid_argument(
        "estimate_tool_cylinder: need CV_8U tool and tip masks of equal size");
  CylinderFit fit;
  const cv::Mat tool = tool_mask > 0, tip = tip_mask > 0;
  if (cv::countNonZero(tip) == 0) {
    fit.why = "empty tip mask";
    return fit;
  }
  // Shaft = tool minus a dilated tip region; its silhouette pixels are the contour samples.
  cv::Mat tip_far;
  const int ex = static_cast<int>(std::ceil(options.tip_exclusion_px));
  cv::dilate(tip, tip_far, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * ex + 1, 2 * ex + 1}));
  cv::Mat shaft = tool & ~tip_far;
  if (cv::countNonZero(shaft) < 2 * options.min_points_per_side) {
    fit.why = "shaft not visible";
    return fit;
  }
  cv::Mat eroded, edge;
  cv::erode(shaft, eroded, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  edge = shaft & ~eroded;
  // Drop the cut where the shaft was separated from the tip and the image border.
  cv::Mat tip_cut;
  cv::dilate(tip_far, tip_cut, cv::Mat(), cv::Point(-1, -1), 1);
  edge &= ~tip_cut;

  // Shaft direction from the second moments of the shaft region.
  const cv::Moments mo = cv::moments(shaft, true);
  const cv::Point2d c(mo.m10 / mo.m00, mo.m01 / mo.m00);
  const double th = 0.5 * std::atan2(2.0 * mo.mu11, mo.mu20 - mo.mu02);
  const cv::Point2d nrm(-std::sin(th), std::cos(th));

  // Only silhouette pixels whose boundary runs along the shaft are contour samples: cuts across
  // the shaft (at the tip exclusion, the image border or the scope's field stop) have their
  // normal along the axis and are dropped.
  cv::Mat shaft_f, gx, gy;
  shaft.convertTo(shaft_f, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(shaft_f, shaft_f, cv::Size(5, 5), 1.0);
  cv::Sobel(shaft_f, gx, CV_32F, 1, 0, 3);
  cv::Sobel(shaft_f, gy, CV_32F, 0, 1, 3);
  std::vector<cv::Point2f> side[2];
  const double m = options.border_margin_px;
  for (int r = 0; r < edge.rows; ++r) {
    const uint8_t* e = edge.ptr<uint8_t>(r);
    for (int col = 0; col < edge.cols; ++col) {
      if (!e[col]) continue;
      if (col < m || r < m || col > edge.cols - 1 - m || r > edge.rows - 1 - m) continue;
      const double ex_ = gx.at<float>(r, col), ey_ = gy.at<float>(r, col);
      const double gn = std::hypot(ex_, ey_);
      if (gn < 1e-6 || std::abs(ex_ * nrm.x + ey_ * nrm.y) < options.min_normal_alignment * gn)
        continue;
      const double off = (col - c.x) * nrm.x + (r - c.y) * nrm.y;
      side[off > 0 ? 1 : 0].emplace_back(static_cast<float>(col), static_cast<float>(r));
    }
  }
  if (static_cast<int>(side[0].size()) < options.min_points_per_side ||
      static_cast<int>(side[1].size()) < options.min_points_per_side) {
    fit.why = "too few contour points on one side of the shaft";
    return fit;
  }
  cv::Vec3d lines[2];
  for (int s = 0; s < 2; ++s) {
    cv::Vec4f L;  // (vx, vy, x0, y0)
    cv::fitLine(side[s], L, cv::DIST_HUBER, 0, 0.01, 0.01);
    // Normal (a, b) = (-vy, vx); the silhouette boundary pixel centres lie half a pixel inside
    // the true edge, so move the line outwards by 0.5 px.
    double a = -L[1], b = L[0];
    double cc = -(a * L[2] + b * L[3]);
    const double side_sign = (a * c.x + b * c.y + cc) > 0 ? 1.0 : -1.0;  // centre's side
    cc += side_sign * 0.5;
    lines[s] = cv::Vec3d(a, b, cc);
  }
  fit.line1_px = lines[0];
  fit.line2_px = lines[1];
  if (!cylinder_from_contour_lines(lines[0], lines[1], c, K, options.shaft_radius_m,
                                   &fit.axis_dir_cam, &fit.axis_point_cam)) {
    fit.why = "degenerate contour lines";
    return fit;
  }
  std::vector<double> depths;
  for (int r = 0; r < tip.rows; ++r) {
    const uint8_t* t = tip.ptr<uint8_t>(r);
    for (int col = 0; col < tip.cols; ++col)
      if (t[col])
        depths.push_back(ray_cylinder_depth({static_cast<double>(col), static_cast<double>(r)}, K,
                                            fit.axis_dir_cam, fit.axis_point_cam,
                                            options.shaft_radius_m));
  }
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  fit.tip_depth_m = depths[depths.size() / 2];
  if (!std::isfinite(fit.tip_depth_m) || fit.tip_depth_m <= 0.0) {
    fit.why = "tip behind the camera";
    return fit;
  }
  fit.ok = true;
  return fit;
}

}  // namespace lapfov::perception
