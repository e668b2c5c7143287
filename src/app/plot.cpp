#include "lapfov/app/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace lapfov::app {

namespace {
cv::Scalar color(int rgb) {
  return cv::Scalar(rgb & 0xff, (rgb >> 8) & 0xff, (rgb >> 16) & 0xff);
}

}  // namespace

std::string tick_label(double v) {
  char buf[32];
  const double a = std::abs(v);
  if (a != 0 && (a < 1e-2 || a >= 1e4))
    std::snprintf(buf, sizeof buf, "%.1e", v);
  else
    std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

namespace {
// "Nice" tick step for a range (1, 2, 5 x 10^k).
double nice_step(double range, int target_ticks) {
  const double raw = range / std::max(1, target_ticks);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10.0 * mag;
}
}  // namespace

std::vector<double> axis_ticks(double lo, double hi, int target) {
  std::vector<double> out;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return out;
  const double step = nice_step(hi - lo, target);
  for (long k = static_cast<long>(std::ceil(lo / step)); k * step <= hi + 1e-9 * step; ++k)
    out.push_back(k == 0 ? 0.0 : k * step);  // -0 would print as "-0"
  return out;
}

void save_plot(const Figure& fig, const std::string& path) {
  const int W = fig.width_px, PH = fig.panel_height_px;
  const int top = 36, bottom = 44, left = 80, right = 170;
  const int H = top + bottom + PH * static_cast<int>(std::max<size_t>(1, fig.panels.size()));
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(img, fig.title, {left, 24}, font, 0.6, {0, 0, 0}, 1, cv::LINE_AA);

  // Shared x range.
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin;
  for (const auto& p : fig.panels)
    for (const auto& s : p.series)
      for (double x : s.x)
        if (std::isfinite(x)) xmin = std::min(xmin, x), xmax = std::max(xmax, x);
  if (!(xmax > xmin)) xmin = 0, xmax = 1;

  for (size_t pi = 0; pi < fig.panels.size(); ++pi) {
    const Panel& p = fig.panels[pi];
    const int y0 = top + static_cast<int>(pi) * PH + 8,
              y1 = top + static_cast<int>(pi + 1) * PH - 22;
    auto ty = [&](double v) { return p.log_y ? std::log10(std::max(v, 1e-12)) : v; };
    double ymin = std::numeric_limits<double>::infinity(), ymax = -ymin;
    for (const auto& s : p.series)
      for (double y : s.y)
        if (std::isfinite(y) && (!p.log_y || y > 0))
          ymin = std::min(ymin, ty(y)), ymax = std::max(ymax, ty(y));
    if (p.band_hi > p.band_lo)
      ymin = std::min(ymin, ty(p.band_lo)), ymax = std::max(ymax, ty(p.band_hi));
    if (!(ymax > ymin)) ymin -= 0.5, ymax += 0.5;
    const double pad = 0.05 * (ymax - ymin);
    ymin -= pad, ymax += pad;
    auto X = [&](double x) {
      return left + static_cast<int>((x - xmin) / (xmax - xmin) * (W - left - right));
    };
    auto Y = [&](double y) {
      return y1 - static_cast<int>((ty(y) - ymin) / (ymax - ymin) * (y1 - y0));
    };
    auto Yt = [&](double t) {
      return y1 - static_cast<int>((t - ymin) / (ymax - ymin) * (y1 - y0));
    };

    if (p.band_hi > p.band_lo)
      cv::rectangle(img, {left, Y(p.band_hi)}, {W - right, Y(p.band_lo)}, {225, 245, 225},
                    cv::FILLED);
    // Grid and ticks.
    for (const double t : axis_ticks(ymin, ymax, 4)) {
      cv::line(img, {left, Yt(t)}, {W - right, Yt(t)}, {230, 230, 230}, 1);
      const std::string lab = p.log_y ? tick_label(std::pow(10.0, t)) : tick_label(t);
      cv::putText(img, lab, {4, Yt(t) + 4}, font, 0.38, {60, 60, 60}, 1, cv::LINE_AA);
    }
    for (const double t : axis_ticks(xmin, xmax, 8)) {
      cv::line(img, {X(t), y0}, {X(t), y1}, {235, 235, 235}, 1);
      if (pi + 1 == fig.panels.size())
        cv::putText(img, tick_label(t), {X(t) - 10, y1 + 16}, font, 0.38, {60, 60, 60}, 1,
                    cv::LINE_AA);
    }
    cv::rectangle(img, {left, y0}, {W - right, y1}, {0, 0, 0}, 1);
    cv::putText(img, p.ylabel, {left + 6, y0 + 16}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);

    int legend_y = y0 + 14;
    for (const auto& s : p.series) {
      const cv::Scalar c = color(s.bgr);
      cv::Point prev(-1, -1);
      for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (p.log_y && s.y[i] <= 0)) {
          prev = {-1, -1};
          continue;
        }
        const cv::Point cur(X(s.x[i]), std::clamp(Y(s.y[i]), y0, y1));
        if (prev.x >= 0 && (!s.dashed || (i / 6) % 2 == 0))
          cv::line(img, prev, cur, c, 2, cv::LINE_AA);
        if (s.x.size() == 1) cv::circle(img, cur, 3, c, cv::FILLED);
        prev = cur;
      }
      cv::line(img, {W - right + 10, legend_y - 4}, {W - right + 34, legend_y - 4}, c, 2);
      cv::putText(img, s.name, {W - right + 40, legend_y}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
      legend_y += 18;
    }
  }
  cv::putText(img, fig.xlabel, {W / 2 - 40, H - 8}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) throw std::runtime_error("cannot write plot '" + path + "'");
}

}  // namespace lapfov::app
