#pragma once
// Tool-tip point from a predicted tip mask (paper §II-A.1: "the center of mass of the segmented
// binary mask"; SPEC §6: largest connected component by default, so a stray false-positive blob
// cannot drag the servo target away from the instrument).
#include <optional>

#include <opencv2/core.hpp>

namespace lapfov::perception {

enum class TipMode {
  kLargestComponent,  ///< centroid of the largest 8-connected component (default)
  kWholeMask,         ///< centroid of every foreground pixel (the paper's literal wording)
  /// kLargestComponent, then moved to the nearest pixel of that component when the centroid
  /// falls outside it (open jaws make V shapes whose centroid lies between the jaws), so the
  /// servo target is always on the instrument.
  kSnapToMask,
};

struct TipPoint {
  cv::Point2d px;   ///< centroid in pixels (x right, y down, pixel centres at integers)
  int area_px = 0;  ///< pixels in the region the centroid was taken over
};

/// `mask`: CV_8UC1, non-zero = tip. Returns nullopt when the mask has no foreground pixel.
std::optional<TipPoint> tip_point(const cv::Mat& mask, TipMode mode = TipMode::kLargestComponent);

/// True if `tip` (rounded to the nearest pixel) lies inside the non-zero region of `gt_mask`.
bool tip_inside(const cv::Point2d& tip, const cv::Mat& gt_mask);

/// The instrument's tip *region* that ITPA scores against (docs/SPEC_NOTES.md): the GT tip mask
/// filled to its convex hull, i.e. the metal plus the space the open jaws enclose. The centroid
/// of any mask lies inside its own convex hull, so a perfect segmentation always scores; with
/// the bare pixels of an open grasper it does not (its centroid falls between the jaws).
/// `gt_mask`: CV_8UC1, non-zero = tip. Returns CV_8UC1 0/255 of the same size (all zero if the
/// mask is empty).
cv::Mat tip_region(const cv::Mat& gt_mask);

}  // namespace lapfov::perception
