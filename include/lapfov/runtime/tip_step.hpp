#pragma once
// The tip-perception step of the online pipeline (paper §II-A, SPEC §6/§9): a frame's tip mask
// (the segmenter's, or the source's ground truth) -> the gated tip point (planning::TipTracker,
// the same tracker the heatmap builder runs over videos) -> the tip depth, the median of the
// depth map (RoboDepth's, or the ground truth) inside the mask.
//
//   TipStep step(opts, &segmenter, &depth);
//   const TipResult r = step.process(frame);   // r.found, r.px, r.depth_m
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/data/frame_source.hpp"
#include "lapfov/planning/tip_track.hpp"

namespace lapfov::perception {
class SegmentationModel;
class DepthPredictor;
}  // namespace lapfov::perception

namespace lapfov::runtime {

struct TipStepOptions {
  planning::TipTrackOptions track;  ///< component choice, tip rule, jump gate, bridging
  bool gt_mask = false;             ///< the source's ground-truth tip mask instead of a segmenter
  bool gt_depth = false;            ///< the source's ground-truth depth instead of a depth model
  /// A mask covering more than this fraction of the image is no tip mask but a segmenter
  /// failure: the frame is rejected as implausible (TipResult::implausible).
  double max_mask_frac = 0.5;
  /// With a segmenter and a depth model, run the depth network on a second thread while the
  /// segmenter runs (the depth map needs only the frame): a frame with a tip takes about the
  /// longer of the two instead of their sum, a frame without one the longer of the two instead
  /// of the segmenter alone (the run is started before the mask is known). The same results
  /// either way; off, depth runs only after a tip is found.
  bool concurrent_depth = true;
  /// With the distal rule: fit the video's circular field stop (planning::detect_field_stop) on
  /// the first N frames processed and measure where instruments enter from it from then on (the
  /// frames before, and a video without a visible circle, from the image border); 0 = the border.
  /// build_heatmap --field-stop fits on the same first N frames before its pass.
  int field_stop_frames = 0;  ///< at most planning::kMaxFieldStopFrames
  /// The online defaults: `gate_px` is the largest tip jump between two processed frames [px]
  /// (0 = no gate: the largest component every frame), no area limits, no tracker bridging.
  static TipStepOptions online(double gate_px, cv::Size image, int reacquire_after = 8);
};

struct TipResult {
  bool found = false;        ///< a tip point and a finite depth
  cv::Point2d px;            ///< tip point [px] (valid when found)
  double depth_m = NAN;      ///< median depth inside the mask [m]
  bool gated = false;        ///< the mask had a tip, but it was rejected (a jump)
  bool implausible = false;  ///< the mask covers more than max_mask_frac of the image
  double seg_ms = 0;         ///< segmenter (or ground-truth mask) time [ms]
  /// Time depth added after the segmenter and tracker [ms]: the depth network's run, or with
  /// concurrent_depth the wait for it (it ran beside the segmenter), on frames without a tip too.
  double depth_ms = 0;
  cv::Mat mask;  ///< the tip mask used (CV_8UC1)
};

class TipStep {
 public:
  /// `seg` / `depth` may be null where the options take the ground truth; they must outlive
  /// the step. Throws std::invalid_argument on a missing model.
  TipStep(const TipStepOptions& options, const perception::SegmentationModel* seg,
          const perception::DepthPredictor* depth);
  ~TipStep();
  TipStep(const TipStep&) = delete;  // owns the depth thread
  TipStep& operator=(const TipStep&) = delete;
  /// One frame. Throws data::DataError when the options need ground truth the frame lacks.
  TipResult process(const data::SourceFrame& frame);
  /// The step after the segmenter, on a given tip mask (CV_8UC1, the frame's size): plausibility,
  /// tracker, depth. process() is the segmenter's (or the ground-truth) mask through this.
  TipResult process_mask(const data::SourceFrame& frame, const cv::Mat& mask, double seg_ms = 0);
  /// Forget the lock and the field stop (next recording).
  void reset();
  /// The field stop in use: nullopt before the fit (field_stop_frames not yet seen), when none
  /// was found, or with field_stop_frames 0. field_stop_fitted() says whether the fit has run.
  const std::optional<planning::FieldStop>& field_stop() const noexcept { return stop_; }
  bool field_stop_fitted() const noexcept { return stop_fitted_; }
  /// Whether the depth network runs beside the segmenter (concurrent_depth with both networks).
  bool concurrent() const noexcept { return worker_ != nullptr; }
  /// A black frame of `image` size through the networks on the threads that will serve them (the
  /// segmenter on the caller's, depth on its own with concurrent_depth), the tracker untouched: a
  /// thread's first forward is several times slower than the rest (docs/RESULTS.md §17), and a
  /// live camera's first frames would queue behind it. No-op on ground truth.
  void warm_up(cv::Size image);

 private:
  class DepthWorker;  // the second thread of concurrent_depth
  TipResult finish(const data::SourceFrame& frame, const cv::Mat& mask, double seg_ms,
                   DepthWorker* running);

  TipStepOptions opt_;
  const perception::SegmentationModel* seg_;
  const perception::DepthPredictor* depth_;
  planning::TipTracker tracker_;
  planning::FieldStopFitter stop_fitter_;  // the first frames, until the field stop is fitted
  std::optional<planning::FieldStop> stop_;
  bool stop_fitted_ = false;
  std::unique_ptr<DepthWorker> worker_;
};

}  // namespace lapfov::runtime
