// Heatmap density fit: tip positions drawn from a known density must give a heatmap whose peak is
// near the true mode and whose shape correlates with the true density; partial results merge
// exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "known_mixture.hpp"
#include "lapfov/planning/heatmap.hpp"

using namespace lapfov::planning;

namespace {

using lapfov::planning::testing::Component;
using lapfov::planning::testing::mixture_map;

// A known, asymmetric two-component Gaussian mixture in normalised coordinates.
const Component kMix[] = {{0.65, 0.42, 0.58, 0.09, 0.07}, {0.35, 0.70, 0.35, 0.06, 0.08}};

cv::Point2d sample(std::mt19937& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Component& c = uni(rng) < kMix[0].w ? kMix[0] : kMix[1];
  return {c.mu_u + c.s_u * n01(rng), c.mu_v + c.s_v * n01(rng)};
}

}  // namespace

TEST(Heatmap, PeakAndShapeMatchKnownDensity) {
  const cv::Size size(320, 256);
  std::mt19937 rng(7);
  TipHistogram hist(256);
  int added = 0;
  for (int i = 0; i < 3500; ++i) added += hist.add(sample(rng));  // the paper used 3506 frames
  ASSERT_GT(added, 3400);
  const DensityFit fit = fit_density(hist, size, {});
  const cv::Mat truth = mixture_map(kMix, size);
  cv::Point true_mode;
  cv::minMaxLoc(truth, nullptr, nullptr, nullptr, &true_mode);
  const double diag = std::hypot(size.width, size.height);
  const double peak_err = cv::norm(cv::Point2d(fit.peak_px - true_mode)) / diag;
  const double corr = correlation(fit.heatmap, truth);
  std::printf("peak error %.4f diag, correlation %.4f, h = (%.4f, %.4f)\n", peak_err, corr,
              fit.bandwidth_u, fit.bandwidth_v);
  EXPECT_LE(peak_err, 0.03);
  EXPECT_GE(corr, 0.9);
  double mx = 0.0;
  cv::minMaxLoc(fit.heatmap, nullptr, &mx);
  EXPECT_EQ(mx, 1.0);
}

TEST(Heatmap, ResolutionIndependent) {
  // The same normalised positions, added from two "videos" of different resolutions, land in the
  // same bins.
  TipHistogram a(128), b(128);
  std::mt19937 rng(3);
  for (int i = 0; i < 500; ++i) {
    const cv::Point2d uv = sample(rng);
    a.add(normalise_px(denormalise_uv(uv, {854, 480}), {854, 480}));
    b.add(normalise_px(denormalise_uv(uv, {320, 256}), {320, 256}));
  }
  EXPECT_EQ(cv::norm(a.counts(), b.counts(), cv::NORM_INF), 0.0);
}

TEST(Heatmap, MergingHalvesEqualsOneRun) {
  std::mt19937 rng(11);
  std::vector<cv::Point2d> pts;
  for (int i = 0; i < 2000; ++i) pts.push_back(sample(rng));
  TipHistogram full(256), first(256), second(256);
  for (size_t i = 0; i < pts.size(); ++i) {
    full.add(pts[i]);
    (i < pts.size() / 2 ? first : second).add(pts[i]);
  }
  TipHistogram merged = TipHistogram::from_counts(second.counts());
  merged.merge(first);  // the other order on purpose
  EXPECT_EQ(merged.total(), full.total());
  const DensityFit a = fit_density(full, {200, 150}, {});
  const DensityFit b = fit_density(merged, {200, 150}, {});
  EXPECT_EQ(cv::norm(a.heatmap, b.heatmap, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.bandwidth_u, b.bandwidth_u);
  EXPECT_EQ(a.peak_px, b.peak_px);
}

TEST(Heatmap, BadInput) {
  TipHistogram empty(64);
  EXPECT_THROW(fit_density(empty, {100, 100}, {}), std::invalid_argument);  // zero detections
  EXPECT_FALSE(empty.add({1.5, 0.2}));
  EXPECT_FALSE(empty.add({NAN, 0.2}));
  TipHistogram other(32);
  EXPECT_THROW(empty.merge(other), std::invalid_argument);
  cv::Mat bad = cv::Mat::zeros(8, 8, CV_64FC1);
  bad.at<double>(2, 3) = NAN;
  EXPECT_THROW(TipHistogram::from_counts(bad), std::invalid_argument);
  bad.at<double>(2, 3) = 0.5;
  EXPECT_THROW(TipHistogram::from_counts(bad), std::invalid_argument);
  KdeOptions k;
  k.bandwidth_scale = 0.0;
  EXPECT_THROW(k.validate(), std::invalid_argument);
}

TEST(Heatmap, FixedBandwidthIsUsed) {
  TipHistogram h(100);
  h.add({0.5, 0.5});
  KdeOptions k;
  k.bandwidth = 0.1;
  const DensityFit f = fit_density(h, {101, 101}, k);
  EXPECT_EQ(f.bandwidth_u, 0.1);
  // A single point: the map is the kernel itself; at one bandwidth from the centre exp(-1/2).
  EXPECT_NEAR(f.heatmap.at<float>(50, 60), std::exp(-0.5 * std::pow((60.5 / 101 - 0.505) / 0.1, 2)),
              1e-3);
}
