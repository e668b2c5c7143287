#pragma once
// Classical tool-depth baseline of Table II: cylinder pose from the shaft's image contours with a
// known shaft radius (our reading of Doignon et al. 2007, "The role of insertion points in the
// detection and positioning of instruments in laparoscopy"). The two straight contour lines of the
// shaft back-project to two planes through the optical centre that are tangent to the cylinder:
//   n_i . d = 0 and n_i . P0 = r   (n_i unit normals oriented towards the tool),
// so the axis direction is d = n1 x n2 and the axis foot P0 (closest point to the centre) solves a
// 2x2 system in span(n1, n2). The tip depth is the median, over the tip-mask pixels, of the depth
// where each pixel's ray meets the cylinder surface. OpenCV + Eigen only.
//
//   lapfov::perception::CylinderOptions opt;          // shaft radius 2.5 mm
//   auto fit = lapfov::perception::estimate_tool_cylinder(tool_mask, tip_mask, K, opt);
//   if (fit.ok) use(fit.tip_depth_m);
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace lapfov::perception {

struct CylinderOptions {
  double shaft_radius_m = 0.0025;  ///< 5 mm instrument
  /// Contour pixels closer than this to the tip mask are dropped: the jaws are not part of the
  /// cylinder [px].
  double tip_exclusion_px = 6.0;
  /// Contour pixels closer than this to the image border are dropped (the shaft leaves the image
  /// there, not a silhouette) [px].
  double border_margin_px = 2.0;
  /// |cos| between a contour pixel's boundary normal and the shaft's image normal below which
  /// the pixel is not a shaft side (cuts across the shaft, jaws).
  double min_normal_alignment = 0.9;
  int min_points_per_side = 8;  ///< fewer contour points on a side = no estimate
  void validate() const;
};

struct CylinderFit {
  bool ok = false;
  std::string why;               ///< reason when !ok
  cv::Vec3d line1_px, line2_px;  ///< image lines a*u + b*v + c = 0, (a, b) unit
  Eigen::Vector3d axis_dir_cam = Eigen::Vector3d::Zero();    ///< unit, camera frame
  Eigen::Vector3d axis_point_cam = Eigen::Vector3d::Zero();  ///< foot of the perpendicular [m]
  double tip_depth_m = 0.0;
};

/// tool_mask, tip_mask: CV_8UC1 (non-zero = inside), same size; K: intrinsics of that size
/// (undistorted images). Never throws for bad masks (returns ok = false with why); throws
/// std::invalid_argument for mismatched types/sizes.
CylinderFit estimate_tool_cylinder(const cv::Mat& tool_mask, const cv::Mat& tip_mask,
                                   const Eigen::Matrix3d& K, const CylinderOptions& options = {});

/// Geometry core, exposed for tests: cylinder axis from two image contour lines (pixel
/// coordinates) and a pixel known to lie inside the silhouette.
bool cylinder_from_contour_lines(const cv::Vec3d& line1_px, const cv::Vec3d& line2_px,
                                 const cv::Point2d& inside_px, const Eigen::Matrix3d& K,
                                 double radius_m, Eigen::Vector3d* axis_dir_cam,
                                 Eigen::Vector3d* axis_point_cam);

/// Depth (z) where the ray through pixel uv first meets the cylinder; if the ray misses, the
/// depth of the ray's closest approach to the axis.
double ray_cylinder_depth(const cv::Point2d& uv, const Eigen::Matrix3d& K,
                          const Eigen::Vector3d& axis_dir_cam,
                          const Eigen::Vector3d& axis_point_cam, double radius_m);

}  // namespace lapfov::perception
