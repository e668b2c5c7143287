#pragma once
// A known, asymmetric Gaussian mixture in normalised image coordinates (u, v in [0, 1]) for the
// heatmap tests: tip positions are drawn from it and the fitted heatmap is compared with it. Each
// test keeps its own mixture values.
#include <cmath>
#include <cstddef>

#include <opencv2/core.hpp>

namespace lapfov::planning::testing {

/// One axis-aligned Gaussian: weight, mean and standard deviation per axis.
struct Component {
  double w, mu_u, mu_v, s_u, s_v;
};

/// The mixture's probability density at (u, v) (each component normalised, weights summing to 1).
template <std::size_t N>
double mixture_density(const Component (&mix)[N], double u, double v) {
  double p = 0.0;
  for (const auto& c : mix) {
    const double a = (u - c.mu_u) / c.s_u, b = (v - c.mu_v) / c.s_v;
    p += c.w / (2 * M_PI * c.s_u * c.s_v) * std::exp(-0.5 * (a * a + b * b));
  }
  return p;
}

/// mixture_density at every pixel centre of an image of size `s` (CV_64FC1).
template <std::size_t N>
cv::Mat mixture_map(const Component (&mix)[N], cv::Size s) {
  cv::Mat m(s, CV_64FC1);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      m.at<double>(y, x) = mixture_density(mix, (x + 0.5) / s.width, (y + 0.5) / s.height);
  return m;
}

}  // namespace lapfov::planning::testing
