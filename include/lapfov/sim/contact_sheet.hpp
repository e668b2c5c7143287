#pragma once
// Contact sheets: a grid of frames, each shown as RGB | depth colour map | tip mask over the
// image | tool mask, so a person can check a generated data set at a glance.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lapfov::sim {

struct SheetItem {
  cv::Mat image_rgb;  ///< CV_8UC3 RGB
  cv::Mat depth;      ///< CV_32F [m] (may be empty)
  cv::Mat tip_mask;   ///< CV_8U (may be empty)
  cv::Mat tool_mask;  ///< CV_8U (may be empty)
  std::string label;
};

/// Returns a BGR image ready for cv::imwrite. Depth is coloured over [depth_lo_m, depth_hi_m].
cv::Mat contact_sheet(const std::vector<SheetItem>& items, int columns, const std::string& title,
                      double depth_lo_m = 0.03, double depth_hi_m = 0.20);

}  // namespace lapfov::sim
