#pragma once
// Metric scale at test time from the robot's own motion (an extension beyond the paper).
//
// RoboDepth learns metric depth from known poses during training, but at inference it sees one
// image, and a model trained on a few placements carries a per-placement scale error (see
// docs/results/depth.md). Once the robot has moved the scope, the same Eq. (2)/(4) machinery
// that trained the network measures that error: warp an earlier frame into the current one with
// the predicted depth multiplied by s and the logged relative pose, and take the s with the lowest
// photometric error. No LibTorch in this header.
//
//   auto est = lapfov::perception::estimate_motion_scale(depth_n, rgb_n, rgb_m, K, T_m_n, fov);
//   tracker.add(est);                          // running median over the accepted estimates
//   double tip_m = tracker.scale() * median_in_mask(depth_n, tip_mask);
#include <deque>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace lapfov::perception {

struct MotionScaleOptions {
  double min_scale = 0.5;  ///< search range of the depth multiplier
  double max_scale = 2.0;
  int steps = 31;        ///< log-spaced candidates, refined by a parabola at the minimum
  int work_width = 160;  ///< resolution the warp runs at [px]
  int work_height = 128;
  double alpha = 0.85;              ///< SSIM weight of Eq. (4)
  double min_baseline_m = 0.005;    ///< shorter camera translations fix the scale too weakly
  double min_valid_fraction = 0.3;  ///< share of pixels valid at every candidate scale
  void validate() const;            ///< throws std::invalid_argument
};

struct MotionScaleEstimate {
  bool ok = false;
  double scale = 1.0;                               ///< multiply the depth by this (1 when !ok)
  double error_at_scale = 0.0, error_at_one = 0.0;  ///< mean Eq. (4) error on the common pixels
  double valid_fraction = 0.0;
  double baseline_m = 0.0;
  std::string why;  ///< reason when !ok
};

/// depth_tgt_m: CV_32FC1 depth of the target (current) view [m], any size; rgb_tgt, rgb_src:
/// CV_8UC3 RGB of the same size; K: their intrinsics [px]; T_src_tgt = inv(T_base_cam_src) *
/// T_base_cam_tgt; fov_mask (optional, CV_8UC1 255 inside, rgb's size): the scope's image circle;
/// roi_mask (optional, same format): only these pixels are scored, e.g. the static tissue around
/// the tool tip (the network's depth can be off by different factors in different places, and the
/// tip's is the one the controller needs; a moving instrument breaks photometric constancy).
/// Throws std::invalid_argument on empty/mismatched inputs or non-finite depth/pose.
MotionScaleEstimate estimate_motion_scale(const cv::Mat& depth_tgt_m, const cv::Mat& rgb_tgt,
                                          const cv::Mat& rgb_src, const Eigen::Matrix3d& K,
                                          const Eigen::Matrix4d& T_src_tgt,
                                          const cv::Mat& fov_mask = {},
                                          const MotionScaleOptions& options = {},
                                          const cv::Mat& roi_mask = {});

/// The region estimate_motion_scale should score for a tool tip: the tip mask dilated by
/// radius_px, minus the instrument (tool_mask, optional). CV_8UC1, 255 inside; empty if the
/// tip mask is empty.
cv::Mat tip_neighbourhood(const cv::Mat& tip_mask, const cv::Mat& tool_mask, int radius_px);

/// Running median (in log scale) of the last `window` accepted estimates of one placement;
/// rejected estimates are ignored. scale() is 1 until one is accepted.
class MotionScaleTracker {
 public:
  explicit MotionScaleTracker(int window = 15);
  void add(const MotionScaleEstimate& e);
  void reset() { log_scales_.clear(); }
  double scale() const;
  int count() const { return static_cast<int>(log_scales_.size()); }

 private:
  int window_;
  std::deque<double> log_scales_;
};

}  // namespace lapfov::perception
