#pragma once
// The circular field stop of a laparoscope video: the dark vignette around the round image the
// scope's optics let through. Instruments enter the view through it, so a whole-instrument mask's
// distal end is measured from that circle (and from the image border where the circle leaves the
// frame), not from the rectangular border alone.
//
//   std::vector<cv::Mat> first_frames = ...;            // a few RGB frames of one video
//   auto stop = lapfov::planning::detect_field_stop(first_frames, {});
//   tracker.set_field_stop(stop);                       // nullopt: no field stop visible
//
// Detection: the bright region (any channel above `dark_threshold` in any of the frames, so dark
// tissue in one frame is bright in another) is cut out, and a circle is fitted (algebraic least
// squares, then refitted on the points within a robust band) to its boundary points that are not
// on the image border. No circle is reported when too little of the boundary lies inside the
// image (no vignette visible), the fit is poor, or the radius is implausible.
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

namespace lapfov::planning {

struct FieldStop {
  cv::Point2d centre_px;    ///< circle centre [px] (may lie outside the image)
  double radius_px = 0.0;   ///< [px]
  double rms_px = 0.0;      ///< RMS distance of the inlier boundary points to the circle [px]
  int inliers = 0;          ///< boundary points the final fit used
  int boundary_points = 0;  ///< boundary points off the image border
};

struct FieldStopOptions {
  int dark_threshold = 24;  ///< max(R,G,B) at or below this is vignette [0..255]
  /// Boundary points off the image border needed, as a share of the fitted circle's
  /// circumference (a vignette seen only in a corner sliver is not fitted).
  double min_boundary_frac = 0.15;
  double max_rms_frac = 0.01;  ///< RMS residual allowed, share of the image diagonal
  /// Radius between these multiples of half the shorter image side (a circle much larger than
  /// the image hardly curves inside it; one much smaller is not a field stop).
  double min_radius_frac = 0.6;
  double max_radius_frac = 3.0;
  void validate() const;  ///< throws std::invalid_argument
};

/// The most frames one video's field-stop fit takes (build_heatmap and deploy --field-stop).
constexpr int kMaxFieldStopFrames = 200;

/// The --field-stop N check every tool shares: N in [0, kMaxFieldStopFrames], and N > 0 only with
/// the distal tip rule (`distal`); std::invalid_argument naming the flag otherwise.
void check_field_stop_frames(int frames, bool distal);

/// detect_field_stop over frames given one at a time, in constant memory: only the brightest
/// channel value of each pixel over the frames so far is kept (all the fit needs).
class FieldStopFitter {
 public:
  /// A CV_8UC3 frame; std::invalid_argument on another type or a size other than the first's.
  void add(const cv::Mat& frame);
  int frames() const noexcept { return frames_; }
  /// The size of the frames added (0x0 before the first): the frames the fit holds for.
  cv::Size size() const noexcept { return brightest_.size(); }
  /// The fit over the frames added (nullopt: none visible); std::invalid_argument if none added.
  std::optional<FieldStop> fit(const FieldStopOptions& opt = {}) const;
  void clear();

 private:
  cv::Mat brightest_;  // CV_8UC1
  int frames_ = 0;
};

/// Fits the field stop over `frames` (CV_8UC3, all the same size) of one video.
std::optional<FieldStop> detect_field_stop(const std::vector<cv::Mat>& frames,
                                           const FieldStopOptions& opt = {});

/// Distance [px] from pixel p to the edge of the visible region (inside the image and inside the
/// field stop when there is one); 0 on or beyond it.
double distance_to_view_edge(const cv::Point2d& p, const cv::Size& image,
                             const std::optional<FieldStop>& stop);

}  // namespace lapfov::planning
