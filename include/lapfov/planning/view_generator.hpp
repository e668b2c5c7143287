#pragma once
// The optimal view generator (paper §II-B.2). Reward per pixel p (Eq. r):
//   r(p) = w1 * DM(p) + w2 * ||p - p_t|| / diag        (w2 <= 0: a moving cost, SPEC §1)
// and the target is the candidate with r > Q0.95(r) closest to the current tip p_t. Criterion 1
// (no frequent view changes): while the tip stays in the preferred region the generator holds
// (target = tip, so the image error is zero and the camera stays still); it issues a new target
// only once the tip has left the region by more than a hysteresis margin.
//
//   lapfov::planning::ViewGenerator gen(heatmap, {320, 256}, opts);   // resizes once, allocates
//   lapfov::planning::ViewDecision d = gen.update(tip_px);            // per frame, no allocation
//   servo_input.target_px = d.target_px;
//   servo_input.target_depth_m = lapfov::planning::target_depth_m(tip_depth_m, depth_opts);
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lapfov::planning {

struct ViewGeneratorOptions {
  double w1 = 1.0;   ///< weight of the heatmap term DM (max 1) [-], > 0
  double w2 = -1.0;  ///< weight of the moving cost, <= 0 [per diagonal, or per px]
  /// Divide ||p - p_t|| by the image diagonal, so w2 means "reward lost per diagonal moved".
  bool normalise_distance = true;
  double quantile = 0.95;  ///< candidates: r > Q_quantile(r) (paper: 0.95), in (0, 1)
  /// Preferred region of criterion 1: DM >= Q_region_quantile(DM), the set the reward rule
  /// selects when moving is free. In (0, 1).
  double region_quantile = 0.95;
  /// A held tip must leave the region by more than this (fraction of the diagonal) before a new
  /// target is chosen: the hysteresis band of criterion 1.
  double hysteresis_diag = 0.03;
  /// A tip this close to the current target (fraction of the diagonal) has arrived: hold there.
  double arrive_diag = 0.02;
  void validate() const;  ///< throws std::invalid_argument
};

enum class ViewMode : std::uint8_t {
  kHold,  ///< tip in the preferred region (or arrived at the target): camera still
  kMove,  ///< tip outside: servo it to target_px
};

struct ViewDecision {
  bool valid = false;  ///< false for a non-finite tip (decision = hold, target = last tip)
  ViewMode mode = ViewMode::kHold;
  bool new_target = false;  ///< the reward rule ran this frame
  cv::Point2f target_px;    ///< where the tip should be in the image [px]; == tip while holding
  float reward = 0.0f;      ///< r at the target (kMove)
  float reward_quantile = 0.0f;  ///< Q(r) of this frame (kMove)
};

/// Reward-rule output of one evaluation.
struct TargetResult {
  cv::Point target_px;
  float reward = 0.0f;
  float reward_quantile = 0.0f;
  int num_candidates = 0;
};

class ViewGenerator {
 public:
  /// `heatmap`: single-channel float/double, finite, non-negative, max > 0, at least 2x2. It is
  /// resized to `image_size` (the camera image) here, once, and renormalised to max 1.
  /// Throws std::invalid_argument naming the problem.
  ViewGenerator(const cv::Mat& heatmap, cv::Size image_size, const ViewGeneratorOptions& opt = {});

  /// Criterion 1 + the reward rule for the current tip [px]. Allocation-free, never throws.
  ViewDecision update(const cv::Point2f& tip_px) noexcept;
  /// The reward rule alone (Eq. P_target), exact Q(r) by a bucket selection. Allocation-free.
  TargetResult compute_target(const cv::Point2f& tip_px) noexcept;

  /// Distance from `px` to the preferred region [px] (0 inside).
  float distance_to_region(const cv::Point2f& px) const noexcept;
  bool in_region(const cv::Point2f& px) const noexcept { return distance_to_region(px) <= 0.0f; }
  /// Back to the initial state (no target, not holding).
  void reset() noexcept;

  const cv::Mat& heatmap() const { return dm_; }  ///< CV_32FC1 at the image size
  float region_level() const { return region_level_; }
  const ViewGeneratorOptions& options() const { return opt_; }

 private:
  ViewGeneratorOptions opt_;
  cv::Size size_;
  cv::Mat dm_;              // CV_32FC1, max 1
  cv::Mat region_dist_px_;  // CV_32FC1, distance to the preferred region
  float region_level_ = 0.0f;
  float dist_scale_ = 0.0f;  // w2 / diag (or w2)
  float hysteresis_px_ = 0.0f, arrive_px_ = 0.0f;
  std::vector<float> w1dm_, r_;
  std::vector<float> bucket_buf_;
  std::vector<std::uint16_t> bucket_;
  std::vector<std::int32_t> cand_;
  std::vector<std::int32_t> bucket_count_;
  // criterion-1 state
  bool holding_ = false;
  bool have_target_ = false;
  bool have_anchor_ = false;
  cv::Point2f target_px_, anchor_px_, last_tip_px_;
};

/// Exact quantile with linear interpolation between order statistics (numpy's default):
/// position q*(n-1) of the sorted values. `values` is reordered. For tests and benchmarks.
float quantile_by_sort(std::vector<float>& values, double q);

/// The reward rule computed the plain way (full reward image, std::sort for Q): the reference the
/// tests and the benchmark compare ViewGenerator against. `dm`: CV_32FC1 at the image size.
TargetResult reference_target(const cv::Mat& dm, const cv::Point2f& tip_px,
                              const ViewGeneratorOptions& opt);

/// Target depth rule (paper §II-B.2: keep the tip depth in [8, 12] — cm, see SPEC §1 — i.e.
/// [0.08, 0.12] m): the target is the tip depth clamped into the interval, so the depth error
/// e_d = d - d_target is zero inside it and the distance to the nearer bound outside.
struct TargetDepthOptions {
  double min_depth_m = 0.08;
  double max_depth_m = 0.12;
  void validate() const;  ///< throws std::invalid_argument
};
double target_depth_m(double tip_depth_m, const TargetDepthOptions& opt) noexcept;
double depth_error_m(double tip_depth_m, const TargetDepthOptions& opt) noexcept;

}  // namespace lapfov::planning
