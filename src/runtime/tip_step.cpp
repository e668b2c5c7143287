#include "lapfov/runtime/tip_step.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "lapfov/data/errors.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/seg_infer.hpp"

namespace lapfov::runtime {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The frame's ground truth `what`, or a DataError naming the frame when the source has none.
const cv::Mat& ground_truth(const data::SourceFrame& f, const cv::Mat& truth, const char* what) {
  if (truth.empty())
    throw data::DataError("frame " + std::to_string(f.index) + ": no ground-truth " + what);
  return truth;
}

}  // namespace

TipStepOptions TipStepOptions::online(double gate_px, cv::Size image, int reacquire_after) {
  if (!(gate_px >= 0.0)) throw std::invalid_argument("--tip-gate must be >= 0");
  TipStepOptions o;
  const double diag = std::hypot(image.width, image.height);
  o.track.nearest_component = gate_px > 0.0;
  o.track.max_jump_diag_per_frame = gate_px > 0.0 ? gate_px / diag : 0.0;
  o.track.reacquire_after = reacquire_after;
  // A lock that fell on a stray blob (after the tool was unseen long enough for the gate to open)
  // lets go once the segmenter's largest component has stayed elsewhere as long.
  o.track.yield_to_largest_after = gate_px > 0.0 ? reacquire_after : 0;
  o.track.min_area_frac = 0.0;
  o.track.max_area_frac = 1.0;
  o.track.max_bridge_frames = 0;
  return o;
}

TipStep::TipStep(const TipStepOptions& options, const perception::SegmentationModel* seg,
                 const perception::DepthPredictor* depth)
    : opt_(options), seg_(seg), depth_(depth), tracker_(options.track) {
  if (!opt_.gt_mask && !seg_) throw std::invalid_argument("TipStep: no segmenter given");
  if (!opt_.gt_depth && !depth_) throw std::invalid_argument("TipStep: no depth model given");
}

TipResult TipStep::process(const data::SourceFrame& f) {
  const auto t0 = Clock::now();
  const cv::Mat mask =
      opt_.gt_mask ? ground_truth(f, f.gt_tip_mask, "tip mask") : seg_->predict_mask(f.rgb);
  return process_mask(f, mask, ms_since(t0));
}

TipResult TipStep::process_mask(const data::SourceFrame& f, const cv::Mat& mask, double seg_ms) {
  TipResult r;
  r.mask = mask;
  r.seg_ms = seg_ms;
  if (cv::countNonZero(mask) > opt_.max_mask_frac * static_cast<double>(mask.total())) {
    r.implausible = true;  // not a tip: the tracker keeps its lock for the next real mask
    return r;
  }
  const planning::TipObservation obs = tracker_.update_mask(f.rgb, r.mask);
  r.gated = obs.rejected_detection;
  const auto t1 = Clock::now();
  if (obs.source != planning::TipSource::kNone) {
    r.px = obs.px;
    const cv::Mat depth =
        opt_.gt_depth ? ground_truth(f, f.gt_depth, "depth") : depth_->predict(f.rgb);
    r.depth_m = perception::median_in_mask(depth, r.mask);
    r.found = std::isfinite(r.depth_m);
  }
  r.depth_ms = ms_since(t1);
  return r;
}

}  // namespace lapfov::runtime
