#include "lapfov/perception/tip.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace lapfov::perception {

std::optional<TipPoint> tip_point(const cv::Mat& mask, TipMode mode) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw std::invalid_argument("tip_point: mask must be a non-empty CV_8UC1 image");
  cv::Mat fg = mask > 0;
  if (cv::countNonZero(fg) == 0) return std::nullopt;
  if (mode == TipMode::kWholeMask) {
    const cv::Moments m = cv::moments(fg, /*binaryImage=*/true);
    return TipPoint{{m.m10 / m.m00, m.m01 / m.m00}, static_cast<int>(std::lround(m.m00))};
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(fg, labels, stats, centroids, 8, CV_32S);
  int best = 1;
  for (int l = 2; l < n; ++l) {
    if (stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = l;
  }
  TipPoint t{{centroids.at<double>(best, 0), centroids.at<double>(best, 1)},
             stats.at<int>(best, cv::CC_STAT_AREA)};
  if (mode == TipMode::kSnapToMask) {
    const int cx = static_cast<int>(std::lround(t.px.x)),
              cy = static_cast<int>(std::lround(t.px.y));
    const bool inside = cx >= 0 && cy >= 0 && cx < labels.cols && cy < labels.rows &&
                        labels.at<int>(cy, cx) == best;
    if (!inside) {
      double best_d2 = std::numeric_limits<double>::infinity();
      cv::Point2d snapped = t.px;
      for (int y = 0; y < labels.rows; ++y) {
        const int* row = labels.ptr<int>(y);
        for (int x = 0; x < labels.cols; ++x) {
          if (row[x] != best) continue;
          const double d2 = (x - t.px.x) * (x - t.px.x) + (y - t.px.y) * (y - t.px.y);
          if (d2 < best_d2) {
            best_d2 = d2;
            snapped = cv::Point2d(x, y);
          }
        }
      }
      t.px = snapped;
    }
  }
  return t;
}

bool tip_inside(const cv::Point2d& tip, const cv::Mat& gt_mask) {
  const int x = static_cast<int>(std::lround(tip.x));
  const int y = static_cast<int>(std::lround(tip.y));
  if (x < 0 || y < 0 || x >= gt_mask.cols || y >= gt_mask.rows) return false;
  return gt_mask.at<unsigned char>(y, x) != 0;
}

cv::Mat tip_region(const cv::Mat& gt_mask) {
  if (gt_mask.empty() || gt_mask.type() != CV_8UC1)
    throw std::invalid_argument("tip_region: mask must be a non-empty CV_8UC1 image");
  cv::Mat region = (gt_mask > 0);
  std::vector<cv::Point> pts;
  cv::findNonZero(region, pts);
  if (pts.size() < 3) return region;
  std::vector<cv::Point> hull;
  cv::convexHull(pts, hull);
  // Exactly the pixel centres inside (or on) the hull; a rasterised polygon would also take
  // pixels its edges merely touch.
  const cv::Rect box = cv::boundingRect(hull);
  for (int y = box.y; y < box.y + box.height; ++y) {
    auto* row = region.ptr<unsigned char>(y);
    for (int x = box.x; x < box.x + box.width; ++x)
      if (!row[x] && cv::pointPolygonTest(hull, cv::Point2f(x, y), false) >= 0) row[x] = 255;
  }
  return region;
}

}  // namespace lapfov::perception
