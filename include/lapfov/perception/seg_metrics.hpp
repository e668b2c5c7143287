#pragma once
// Per-image segmentation metrics for Table I (paper §III-B): IoU, Dice (= F1), Recall,
// Precision on the tip class, and the ITPA hit (predicted tip point inside the GT tip region, the
// GT tip mask filled to its convex hull; the strict on-mask hit is kept beside it).
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/perception/tip.hpp"

namespace lapfov::perception {

struct SegImageMetrics {
  double iou = 0, dice = 0, recall = 0, precision = 0;
  /// ITPA success: the tip point lies in tip_region(gt). An image without GT tip counts as a
  /// success only if nothing is predicted.
  bool tip_hit = false;
  /// The strict reading: the tip point lies on a GT tip pixel (an open grasper's own centroid
  /// often does not, so even a perfect segmentation can miss).
  bool tip_hit_on_mask = false;
  std::optional<TipPoint> tip;  ///< predicted tip point, nullopt if the prediction is empty
  long tp = 0, fp = 0, fn = 0;
};

/// `pred`, `gt`: CV_8UC1 of equal size, non-zero = tip. Conventions for empty sets (so an image
/// without tool scores 1 when nothing is predicted): IoU = Dice = 1 when pred and gt are both
/// empty; Recall = 1 when gt is empty; Precision = 1 when pred is empty.
SegImageMetrics seg_image_metrics(const cv::Mat& pred, const cv::Mat& gt,
                                  TipMode mode = TipMode::kLargestComponent);

struct MeanStd {
  double mean = 0, std = 0;  ///< population std over images, as Table I's "±"
};

struct SegSummary {
  int num_images = 0;
  MeanStd iou, dice, recall, precision;
  double itpa = 0;          ///< share of images with tip_hit, in [0,1]
  double itpa_on_mask = 0;  ///< share of images with tip_hit_on_mask, in [0,1]
};

SegSummary summarize(const std::vector<SegImageMetrics>& per_image);

/// Overlay for reports: image (RGB) with GT contour green, the ITPA tip region's outline orange,
/// prediction tinted red, tip point as a cross (yellow if an ITPA hit, magenta otherwise).
/// Returns RGB CV_8UC3.
cv::Mat seg_overlay(const cv::Mat& rgb, const cv::Mat& pred, const cv::Mat& gt,
                    const SegImageMetrics& m);

}  // namespace lapfov::perception
