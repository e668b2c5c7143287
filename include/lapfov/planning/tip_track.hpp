#pragma once
// The one way the project finds the tool tip in a stream of segmented frames, used by the heatmap
// builder over surgical videos and by the online pipeline (runtime::TipStep) alike: of the mask's
// components, the one nearest the last accepted tip while locked (else the largest); its tip point
// by the configured rule; rejection of implausible detections (too small or too large a blob, or a
// jump no hand makes between two frames, re-acquired after a few consecutive rejections); and an
// OpenCV CSRT tracker to bridge frames where the segmenter misses (the paper tracks the tool with
// PAWSS, §II-B.1; off where it costs too much, e.g. online).
//
//   lapfov::planning::TipTracker tracker({});
//   for (each frame) {
//     auto obs = tracker.update_mask(frame_rgb, segmenter_mask);
//     if (obs.source != lapfov::planning::TipSource::kNone) hist.add(...obs.px...);
//   }
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/planning/field_stop.hpp"

namespace lapfov::planning {

/// The point of a mask component that stands for the tool tip.
enum class TipRule {
  kCentroid,  ///< the component's centre of mass (tip masks: paper §II-A.1)
  kDistal,    ///< its pixel farthest from where it enters the view (whole-instrument masks)
};

/// "largest" (centroid of the chosen component) | "distal", the names of --tip-mode; throws
/// std::invalid_argument naming the choices.
TipRule parse_tip_rule(const std::string& s);
const char* to_string(TipRule r) noexcept;

struct TipTrackOptions {
  TipRule rule = TipRule::kCentroid;
  /// While locked, take the mask component whose tip point is nearest the last tip (else the
  /// largest): a stray blob elsewhere (a highlight, the shaft at the field stop) cannot win.
  bool nearest_component = true;
  /// With nearest_component: after this many consecutive frames in which the largest component
  /// lies beyond the jump gate from the lock, the lock is dropped and the largest is acquired, so
  /// a stray blob the lock fell onto cannot hold it while the tool is seen elsewhere (0 = never).
  int yield_to_largest_after = 0;
  /// A detection farther than this from the last tip (fraction of the image diagonal per elapsed
  /// frame, capped at 1 diagonal) is a jump and rejected; <= 0 disables the check.
  double max_jump_diag_per_frame = 0.1;
  /// After this many consecutive rejected detections the next one is accepted as a re-acquisition
  /// (the tool really moved while unseen, or the first lock was the outlier).
  int reacquire_after = 3;
  /// Tip blobs smaller/larger than these shares of the image are noise/implausible.
  double min_area_frac = 1e-5;
  double max_area_frac = 0.2;
  /// Consecutive frames the tracker may bridge after the last accepted detection; 0 = no tracker.
  int max_bridge_frames = 10;
  /// Side of the square tracker box around the tip, fraction of the image diagonal.
  double box_diag = 0.08;
  void validate() const;  ///< throws std::invalid_argument
};

struct TipDetection {
  cv::Point2d px;   ///< tip point [px]
  int area_px = 0;  ///< area of the blob it came from
};

enum class TipSource { kNone, kSegmenter, kTracker };

struct TipObservation {
  TipSource source = TipSource::kNone;
  cv::Point2d px;                   ///< valid unless source == kNone
  int area_px = 0;                  ///< area of the accepted detection's blob (0 if bridged)
  bool rejected_detection = false;  ///< the segmenter gave a point and it was rejected
};

/// Tip of an instrument from a whole-instrument mask (e.g. CholecSeg8k labels, where the centroid
/// lies mid-shaft): in the largest 8-connected component, the pixel farthest, walking along the
/// component (8-connected geodesic distance), from where it enters the image (its pixels nearest
/// the image border: on it when the component touches it, else the end of a partly segmented
/// shaft nearest the border). A hook's bent end is found at its end, not at the bend; where two
/// crossing instruments' masks merge, each part is walked from its own entry (see
/// distal_tip_points) and the longer walk gives the tip. With the video's circular field stop,
/// "border" is the edge of the visible region: the circle, or the image border where the circle
/// leaves the frame (distance_to_view_edge). nullopt for an empty mask. `mask`: CV_8UC1,
/// non-zero = instrument.
std::optional<TipDetection> distal_tip_point(const cv::Mat& mask,
                                             const std::optional<FieldStop>& stop = std::nullopt);

/// Every instrument's tip: each component of at least `min_area_px` pixels is split among the
/// places where it enters the view (runs of its pixels nearest the edge, runs closer than 3 px
/// joined), each pixel going to the entry nearest along the component; each part of at least
/// `min_area_px` pixels gives its farthest pixel (area_px: the part's). Two instruments whose
/// masks merge where they cross give two tips. With `min_edge_distance_px` > 0, a part whose far
/// end lies nearer than that to the edge of the view (distance_to_view_edge) gives none: it ends
/// where the instrument leaves the view. Sorted by area, largest first.
std::vector<TipDetection> distal_tip_points(const cv::Mat& mask, int min_area_px,
                                            const std::optional<FieldStop>& stop = std::nullopt,
                                            double min_edge_distance_px = 0.0);

class TipTracker {
 public:
  explicit TipTracker(const TipTrackOptions& opt);
  ~TipTracker();
  TipTracker(TipTracker&&) noexcept;
  TipTracker& operator=(TipTracker&&) noexcept;

  /// `frame`: CV_8UC3; `det`: the segmenter's tip or nullopt when it found none; `frame_step`:
  /// frames since the previous call (>= 1; N with `--every N`).
  TipObservation update(const cv::Mat& frame, const std::optional<TipDetection>& det,
                        int frame_step = 1);
  /// The same from a segmentation mask (CV_8UC1, non-zero = tip or instrument), by the options'
  /// rule and component choice. `area_px` of the observation is the chosen component's.
  TipObservation update_mask(const cv::Mat& frame, const cv::Mat& mask, int frame_step = 1);
  /// The video's field stop (detect_field_stop) for the kDistal rule; nullopt = the image border.
  void set_field_stop(const std::optional<FieldStop>& stop);
  /// Forget everything (next video), the field stop included.
  void reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lapfov::planning
