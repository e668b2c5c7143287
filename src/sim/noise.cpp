#include "noise.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>

namespace lapfov::sim::detail {

cv::Mat fbm(int size, int cells, int octaves, double persistence, std::mt19937_64& rng) {
  // Fields whose finest octave spans >= 8 texels are band-limited: build them at half size and
  // upsample (same look, a quarter of the work).
  if (size >= 256 && size / (cells << (octaves - 1)) >= 8) {
    cv::Mat half = fbm(size / 2, cells, octaves, persistence, rng), up;
    cv::resize(half, up, cv::Size(size, size), 0, 0, cv::INTER_LINEAR);
    return up;
  }
  std::uniform_real_distribution<float> u(0.f, 1.f);
  cv::Mat acc = cv::Mat::zeros(size, size, CV_32F);
  double amp = 1.0, total = 0.0;
  for (int o = 0; o < octaves; ++o) {
    const int c = std::min(size, cells << o);
    cv::Mat g(c + 3, c + 3, CV_32F);
    for (int i = 0; i < g.rows; ++i)
      for (int j = 0; j < g.cols; ++j) g.at<float>(i, j) = u(rng);
    cv::Mat up;
    // Bicubic for the coarse octaves (no visible grid); bilinear is indistinguishable and much
    // cheaper once a cell spans only a few texels.
    const int interp = (size / c) > 24 ? cv::INTER_CUBIC : cv::INTER_LINEAR;
    cv::resize(g, up, cv::Size(size * (c + 3) / c, size * (c + 3) / c), 0, 0, interp);
    const int off = size * 1 / c;  // crop away the border cells where interpolation clamps
    cv::scaleAdd(up(cv::Rect(off, off, size, size)), amp, acc, acc);
    total += amp;
    amp *= persistence;
  }
  acc /= total;
  return acc;
}

cv::Mat ridged(int size, int cells, int octaves, std::mt19937_64& rng) {
  cv::Mat n = fbm(size, cells, octaves, 0.5, rng);
  cv::Mat r = 1.0 - cv::abs(2.0 * n - 1.0);
  return r;
}

void draw_vessels(cv::Mat& mask, int count, double thickness_px, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  struct Seed {
    cv::Point2d p;
    double heading, width;
    int steps;
  };
  std::vector<Seed> stack;
  for (int i = 0; i < count; ++i)
    stack.push_back({{u(rng) * mask.cols, u(rng) * mask.rows},
                     u(rng) * 2 * M_PI,
                     thickness_px * (0.6 + 0.8 * u(rng)),
                     60 + static_cast<int>(u(rng) * 120)});
  int budget = count * 8;
  while (!stack.empty() && budget-- > 0) {
    Seed s = stack.back();
    stack.pop_back();
    std::vector<cv::Point> pts{s.p};
    double h = s.heading, w = s.width;
    cv::Point2d p = s.p;
    const double step = std::max(2.0, 0.004 * mask.cols);
    for (int k = 0; k < s.steps; ++k) {
      h += 0.25 * n(rng);
      p += step * cv::Point2d(std::cos(h), std::sin(h));
      pts.emplace_back(p);
      if (w > 1.0 && u(rng) < 0.03)
        stack.push_back(
            {p, h + (u(rng) < 0.5 ? 1 : -1) * (0.5 + 0.6 * u(rng)), w * 0.6, s.steps / 2});
      if (k % 12 == 11) {
        cv::polylines(mask, pts, false, cv::Scalar(1.0), std::max(1, static_cast<int>(w)),
                      cv::LINE_AA);
        pts = {pts.back()};
        w *= 0.97;
      }
    }
    cv::polylines(mask, pts, false, cv::Scalar(1.0), std::max(1, static_cast<int>(w)), cv::LINE_AA);
  }
}

}  // namespace lapfov::sim::detail
