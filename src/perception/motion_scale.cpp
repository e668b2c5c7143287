#include "lapfov/perception/motion_scale.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <torch/torch.h>
#include <opencv2/imgproc.hpp>

#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/photometric.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/warp.hpp"

namespace lapfov::perception {

void MotionScaleOptions::validate() const {
  if (!(min_scale > 0.0 && max_scale > min_scale))
    throw std::invalid_argument("motion scale: need 0 < min_scale < max_scale");
  if (steps < 3) throw std::invalid_argument("motion scale: steps must be >= 3");
  if (work_width < 8 || work_height < 8)
    throw std::invalid_argument("motion scale: work size must be at least 8x8");
  if (!(alpha >= 0.0 && alpha <= 1.0))
    throw std::invalid_argument("motion scale: alpha must be in [0, 1]");
  if (!(min_baseline_m >= 0.0) || !(min_valid_fraction >= 0.0 && min_valid_fraction <= 1.0))
    throw std::invalid_argument("motion scale: min_baseline_m >= 0, min_valid_fraction in [0, 1]");
}

namespace {
// A CV_8UC1 mask area-resized to (w, h) and thresholded, as a 0/1 float map; all ones if empty.
cv::Mat mask_at(const cv::Mat& mask, int w, int h, int threshold) {
  cv::Mat out = cv::Mat::ones(h, w, CV_32F);
  if (mask.empty()) return out;
  cv::Mat r;
  cv::resize(mask, r, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  cv::Mat(r > threshold).convertTo(out, CV_32F, 1.0 / 255.0);
  return out;
}
}  // namespace

MotionScaleEstimate estimate_motion_scale(const cv::Mat& depth_tgt_m, const cv::Mat& rgb_tgt,
                                          const cv::Mat& rgb_src, const Eigen::Matrix3d& K,
                                          const Eigen::Matrix4d& T_src_tgt, const cv::Mat& fov_mask,
                                          const MotionScaleOptions& o, const cv::Mat& roi_mask) {
  o.validate();
  if (depth_tgt_m.empty() || depth_tgt_m.type() != CV_32FC1)
    throw std::invalid_argument("motion scale: depth must be a non-empty CV_32FC1 map");
  if (rgb_tgt.empty() || rgb_tgt.type() != CV_8UC3 || rgb_src.size() != rgb_tgt.size() ||
      rgb_src.type() != CV_8UC3)
    throw std::invalid_argument("motion scale: target and source must be CV_8UC3 of one size");
  if (!fov_mask.empty() && (fov_mask.size() != rgb_tgt.size() || fov_mask.type() != CV_8UC1))
    throw std::invalid_argument("motion scale: fov mask must be CV_8UC1 of the images' size");
  if (!roi_mask.empty() && (roi_mask.size() != rgb_tgt.size() || roi_mask.type() != CV_8UC1))
    throw std::invalid_argument("motion scale: roi mask must be CV_8UC1 of the images' size");
  if (!T_src_tgt.allFinite() || !K.allFinite())
    throw std::invalid_argument("motion scale: non-finite pose or intrinsics");
  if (!cv::checkRange(depth_tgt_m))
    throw std::invalid_argument("motion scale: depth map contains NaN or Inf");

  MotionScaleEstimate est;
  est.baseline_m = T_src_tgt.topRightCorner<3, 1>().norm();
  if (est.baseline_m < o.min_baseline_m) {
    est.why = "camera baseline below min_baseline_m";
    return est;
  }
  const int w = o.work_width, h = o.work_height;
  const Eigen::Matrix3d Kw = scale_intrinsics(K, rgb_tgt.cols, rgb_tgt.rows, w, h);
  cv::Mat d;
  cv::resize(depth_tgt_m, d, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  // The image circle keeps only pixels wholly inside it after the area resize; the ROI any
  // pixel mostly inside.
  cv::Mat fov = mask_at(fov_mask, w, h, 250), roi = mask_at(roi_mask, w, h, 127);

  torch::NoGradGuard ng;
  const int S = o.steps;
  std::vector<double> scales(S);
  for (int k = 0; k < S; ++k)
    scales[k] = o.min_scale * std::pow(o.max_scale / o.min_scale, k / double(S - 1));
  const auto T = rgb_to_tensor(rgb_tgt, w, h);
  const auto fov_t = torch::from_blob(fov.data, {1, 1, h, w}, torch::kFloat32).clone();
  const auto scored = fov_t * torch::from_blob(roi.data, {1, 1, h, w}, torch::kFloat32);
  // The source's image circle travels through the warp as a fourth channel (as in training).
  const auto Sx = torch::cat({rgb_to_tensor(rgb_src, w, h), fov_t}, 1).expand({S, 4, h, w});
  const auto D = torch::from_blob(d.data, {1, 1, h, w}, torch::kFloat32).clamp_min(1e-4);
  const auto s_t =
      torch::tensor(std::vector<float>(scales.begin(), scales.end())).view({S, 1, 1, 1});
  const auto wr = warp_to_target(Sx.contiguous(), D * s_t, to_tensor(Kw), to_tensor(T_src_tgt));
  const auto recon = wr.image.narrow(1, 0, 3);
  const auto valid_s = wr.valid * (wr.image.narrow(1, 3, 1) > 0.999).to(torch::kFloat32) * scored;
  // Score every candidate on the same pixels: those valid at all of them.
  const auto common = std::get<0>(valid_s.min(0, true));
  const double n_common = common.sum().item<double>();
  est.valid_fraction = n_common / std::max(1.0, scored.sum().item<double>());
  if (est.valid_fraction < o.min_valid_fraction || n_common < 1) {
    est.why = "too few pixels valid at every candidate scale";
    return est;
  }
  const auto err = photometric_error(T.expand({S, 3, h, w}), recon, o.alpha);
  const auto mean = ((err * common).sum({1, 2, 3}) / n_common).contiguous();
  std::vector<double> e(S);
  for (int k = 0; k < S; ++k) e[k] = mean[k].item<double>();
  const int kb = static_cast<int>(std::min_element(e.begin(), e.end()) - e.begin());
  if (kb == 0 || kb == S - 1) {
    est.why = "lowest error at the edge of the search range";
    return est;
  }
  // Parabola through the minimum and its neighbours, in log scale (equal spacing).
  const double a = e[kb - 1], b = e[kb], c = e[kb + 1];
  const double den = a - 2 * b + c;
  const double off = den > 0 ? std::clamp(0.5 * (a - c) / den, -0.5, 0.5) : 0.0;
  const double step = std::log(scales[1] / scales[0]);
  est.scale = std::exp(std::log(scales[kb]) + off * step);
  est.error_at_scale = b;
  // The error at 1 on the same pixels (interpolated between the candidates around 1).
  const double l1 = -std::log(o.min_scale) / step;
  if (l1 >= 0 && l1 <= S - 1) {
    const int i0 = std::min(S - 2, static_cast<int>(l1));
    est.error_at_one = e[i0] + (l1 - i0) * (e[i0 + 1] - e[i0]);
  }
  est.ok = true;
  return est;
}

cv::Mat tip_neighbourhood(const cv::Mat& tip_mask, const cv::Mat& tool_mask, int radius_px) {
  if (tip_mask.empty() || cv::countNonZero(tip_mask) == 0) return {};
  cv::Mat roi;
  const int r = std::max(1, radius_px);
  cv::dilate(tip_mask > 0, roi,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  if (!tool_mask.empty()) roi.setTo(0, tool_mask > 0);
  return roi;
}

MotionScaleTracker::MotionScaleTracker(int window) : window_(std::max(1, window)) {}

void MotionScaleTracker::add(const MotionScaleEstimate& e) {
  if (!e.ok || !(e.scale > 0) || !std::isfinite(e.scale)) return;
  log_scales_.push_back(std::log(e.scale));
  while (static_cast<int>(log_scales_.size()) > window_) log_scales_.pop_front();
}

double MotionScaleTracker::scale() const {
  if (log_scales_.empty()) return 1.0;
  std::vector<double> v(log_scales_.begin(), log_scales_.end());
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + mid));
  return std::exp(m);
}

}  // namespace lapfov::perception
