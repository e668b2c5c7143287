#include "lapfov/sim/contact_sheet.hpp"

#include <algorithm>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace lapfov::sim {

cv::Mat contact_sheet(const std::vector<SheetItem>& items, int columns, const std::string& title,
                      double lo, double hi) {
  if (items.empty()) return cv::Mat(64, 256, CV_8UC3, cv::Scalar(40, 40, 40));
  const int w = items[0].image_rgb.cols, h = items[0].image_rgb.rows;
  bool any_gt = false;
  for (const auto& it : items) any_gt = any_gt || !it.depth.empty();
  const int panels = any_gt ? 4 : 1;
  const int cell_w = w * panels + 8, cell_h = h + 20;
  columns = std::max(1, std::min<int>(columns, static_cast<int>(items.size())));
  const int rows = (static_cast<int>(items.size()) + columns - 1) / columns;
  const int header = 48;
  cv::Mat sheet(header + rows * cell_h, columns * cell_w, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::putText(sheet, title, {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 1,
              cv::LINE_AA);
  if (any_gt) {
    char legend[160];
    std::snprintf(
        legend, sizeof legend,
        "per frame: RGB | z-depth (turbo, %.0f-%.0f mm) | tip mask (green) | tool mask (red)",
        lo * 1000, hi * 1000);
    cv::putText(sheet, legend, {8, 40}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {200, 200, 200}, 1,
                cv::LINE_AA);
  }
  for (size_t i = 0; i < items.size(); ++i) {
    const SheetItem& it = items[i];
    const int cx = static_cast<int>(i % columns) * cell_w,
              cy = header + static_cast<int>(i / columns) * cell_h;
    cv::Mat bgr;
    cv::cvtColor(it.image_rgb, bgr, cv::COLOR_RGB2BGR);
    if (bgr.size() != cv::Size(w, h)) cv::resize(bgr, bgr, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    bgr.copyTo(sheet(cv::Rect(cx, cy, w, h)));
    if (any_gt && it.depth.empty()) {
      cv::putText(sheet, "(no ground truth)", {cx + w + 10, cy + h / 2}, cv::FONT_HERSHEY_SIMPLEX,
                  0.5, {160, 160, 160}, 1, cv::LINE_AA);
    } else if (any_gt) {
      cv::Mat d8;
      it.depth.convertTo(d8, CV_8U, 255.0 / (hi - lo), -255.0 * lo / (hi - lo));
      cv::Mat dc;
      cv::applyColorMap(d8, dc, cv::COLORMAP_TURBO);
      dc.setTo(cv::Scalar(0, 0, 0), it.depth <= 0);
      dc.copyTo(sheet(cv::Rect(cx + w, cy, w, h)));
      cv::Mat ov = bgr.clone();
      if (!it.tip_mask.empty()) ov.setTo(cv::Scalar(0, 255, 0), it.tip_mask > 0);
      cv::addWeighted(bgr, 0.45, ov, 0.55, 0, ov);
      ov.copyTo(sheet(cv::Rect(cx + 2 * w, cy, w, h)));
      cv::Mat tm(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
      if (!it.tool_mask.empty()) tm.setTo(cv::Scalar(0, 0, 200), it.tool_mask > 0);
      if (!it.tip_mask.empty()) tm.setTo(cv::Scalar(0, 220, 0), it.tip_mask > 0);
      tm.copyTo(sheet(cv::Rect(cx + 3 * w, cy, w, h)));
    }
    cv::putText(sheet, it.label, {cx + 4, cy + h + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.42,
                {220, 220, 220}, 1, cv::LINE_AA);
  }
  return sheet;
}

}  // namespace lapfov::sim
