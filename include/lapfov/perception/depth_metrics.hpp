#pragma once
// Depth evaluation of Table II (paper §III, SPEC §7): tool-tip depth as the median of a depth map
// inside the tip mask, AbsRel / RMSE per GT-depth bin and overall, dense AbsRel / RMSE / δ<1.25.
// No LibTorch: the classical baseline and the tools share these.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lapfov::perception {

/// Median of `depth_m` (CV_32F) over pixels where `mask` (CV_8U) is non-zero and the depth is
/// finite and > 0. NaN when no pixel qualifies.
double median_in_mask(const cv::Mat& depth_m, const cv::Mat& mask);

struct TipDepthSample {
  double gt_m = 0.0;    ///< ground-truth tip depth [m]
  double pred_m = 0.0;  ///< estimated tip depth [m]
};

struct DepthBinStats {
  double lo_m = 0.0, hi_m = 0.0;  ///< bin [lo, hi) (the last bin is closed) [m]
  int count = 0;                  ///< 0 = empty bin: the statistics below are meaningless
  double abs_rel_mean = 0.0;      ///< mean over samples of |pred - gt| / gt
  double abs_rel_std = 0.0;
  double rmse_m = 0.0;         ///< sqrt(mean (pred - gt)^2)
  double abs_err_std_m = 0.0;  ///< std over samples of |pred - gt| (the "±" of the RMSE)
  bool empty() const { return count == 0; }
};

struct TipDepthReport {
  std::vector<DepthBinStats> bins;
  DepthBinStats overall;  ///< over all samples inside [edges.front(), edges.back()]
  int num_outside = 0;    ///< samples whose GT falls outside every bin
};

/// Default bin edges of SPEC §1: [0.04,0.08), [0.08,0.12), [0.12,0.16] m.
std::vector<double> default_depth_bin_edges();

/// Statistics per bin of the GT depth; samples outside the edges only count in num_outside.
/// Throws std::invalid_argument for fewer than 2 or non-increasing edges.
TipDepthReport tip_depth_report(const std::vector<TipDepthSample>& samples,
                                const std::vector<double>& bin_edges_m);

/// Dense per-pixel metrics, averaged per frame then over frames (monodepth convention).
struct DenseDepthMetrics {
  int frames = 0;
  double abs_rel = 0.0, rmse_m = 0.0, delta_1_25 = 0.0;
};

class DenseDepthAccumulator {
 public:
  /// Pixels with gt in [min_depth_m, max_depth_m] (and finite) count; mask (optional CV_8U)
  /// restricts them further.
  DenseDepthAccumulator(double min_depth_m, double max_depth_m)
      : min_m_(min_depth_m), max_m_(max_depth_m) {}
  void add(const cv::Mat& pred_m, const cv::Mat& gt_m, const cv::Mat& mask = cv::Mat());
  DenseDepthMetrics result() const;

 private:
  double min_m_, max_m_;
  int frames_ = 0;
  double sum_abs_rel_ = 0.0, sum_rmse_ = 0.0, sum_delta_ = 0.0;
};

/// One method's block of Table II.
struct DepthMethodResult {
  std::string method;  ///< "RoboDepth", "Cylinder (Doignon 2007)"
  TipDepthReport tip;
  DenseDepthMetrics dense;  ///< frames = 0 when the method gives no dense map
  double time_per_frame_s = 0.0;
  int frames = 0, failures = 0;  ///< frames tried; frames without an estimate
};

/// JSON document {"methods":[...]} with nulls for empty bins; `extra` is merged at top level
/// (a JSON object text, e.g. the data/model description), empty for none.
std::string depth_results_to_json(const std::vector<DepthMethodResult>& results,
                                  const std::string& extra_json = "");
/// Markdown in the layout of the paper's Table II (AbsRel %, RMSE mm, time), one row per bin.
std::string depth_results_to_markdown(const std::vector<DepthMethodResult>& results);

}  // namespace lapfov::perception
