#include "lapfov/perception/seg_metrics.hpp"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace lapfov::perception {

SegImageMetrics seg_image_metrics(const cv::Mat& pred, const cv::Mat& gt, TipMode mode) {
  if (pred.empty() || gt.empty() || pred.size() != gt.size() || pred.type() != CV_8UC1 ||
      gt.type() != CV_8UC1)
    throw std::invalid_argument("seg_image_metrics: pred and gt must be CV_8UC1 of equal size");
  const cv::Mat p = pred > 0, g = gt > 0;
  SegImageMetrics m;
  m.tp = cv::countNonZero(p & g);
  m.fp = cv::countNonZero(p & ~g);
  m.fn = cv::countNonZero(~p & g);
  const double tp = m.tp, fp = m.fp, fn = m.fn;
  m.iou = (tp + fp + fn) > 0 ? tp / (tp + fp + fn) : 1.0;
  m.dice = (2 * tp + fp + fn) > 0 ? 2 * tp / (2 * tp + fp + fn) : 1.0;
  m.recall = (tp + fn) > 0 ? tp / (tp + fn) : 1.0;
  m.precision = (tp + fp) > 0 ? tp / (tp + fp) : 1.0;
  m.tip = tip_point(p, mode);
  const bool gt_has_tip = (tp + fn) > 0;
  if (gt_has_tip) {
    m.tip_hit = m.tip && tip_inside(m.tip->px, tip_region(g));
    m.tip_hit_on_mask = m.tip && tip_inside(m.tip->px, g);
  } else {
    m.tip_hit = m.tip_hit_on_mask = !m.tip.has_value();
  }
  return m;
}

namespace {
template <typename F>
MeanStd mean_std(const std::vector<SegImageMetrics>& v, F get) {
  MeanStd r;
  if (v.empty()) return r;
  for (const auto& m : v) r.mean += get(m);
  r.mean /= v.size();
  for (const auto& m : v) r.std += (get(m) - r.mean) * (get(m) - r.mean);
  r.std = std::sqrt(r.std / v.size());
  return r;
}
}  // namespace

SegSummary summarize(const std::vector<SegImageMetrics>& v) {
  SegSummary s;
  s.num_images = static_cast<int>(v.size());
  s.iou = mean_std(v, [](const SegImageMetrics& m) { return m.iou; });
  s.dice = mean_std(v, [](const SegImageMetrics& m) { return m.dice; });
  s.recall = mean_std(v, [](const SegImageMetrics& m) { return m.recall; });
  s.precision = mean_std(v, [](const SegImageMetrics& m) { return m.precision; });
  int hits = 0, hits_on_mask = 0;
  for (const auto& m : v) {
    hits += m.tip_hit ? 1 : 0;
    hits_on_mask += m.tip_hit_on_mask ? 1 : 0;
  }
  s.itpa = v.empty() ? 0.0 : static_cast<double>(hits) / v.size();
  s.itpa_on_mask = v.empty() ? 0.0 : static_cast<double>(hits_on_mask) / v.size();
  return s;
}

cv::Mat seg_overlay(const cv::Mat& rgb, const cv::Mat& pred, const cv::Mat& gt,
                    const SegImageMetrics& m) {
  cv::Mat out = rgb.clone();
  cv::Mat tint(out.size(), CV_8UC3, cv::Scalar(255, 0, 0));
  cv::Mat blended;
  cv::addWeighted(out, 0.5, tint, 0.5, 0, blended);
  blended.copyTo(out, pred > 0);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(gt > 0, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (cv::countNonZero(gt) > 0) {  // the ITPA region (hull, orange) under the GT contour (green)
    std::vector<std::vector<cv::Point>> hull;
    cv::findContours(tip_region(gt), hull, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(out, hull, -1, cv::Scalar(0, 140, 255), 1);
  }
  cv::drawContours(out, contours, -1, cv::Scalar(0, 255, 0), 1);
  if (m.tip) {
    const cv::Scalar c = m.tip_hit ? cv::Scalar(255, 255, 0) : cv::Scalar(255, 0, 255);
    cv::drawMarker(out,
                   cv::Point(static_cast<int>(std::lround(m.tip->px.x)),
                             static_cast<int>(std::lround(m.tip->px.y))),
                   c, cv::MARKER_CROSS, 12, 2);
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "IoU %.3f", m.iou);
  cv::putText(out, buf, {4, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1);
  return out;
}

}  // namespace lapfov::perception
