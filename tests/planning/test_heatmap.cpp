// Heatmap density fit: tip positions drawn from a known density must give a heatmap whose peak is
// near the true mode and whose shape correlates with the true density; partial results merge
// exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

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

// The figure: the overlay's frame on top (unchanged but for the annotated positions' markers), a
// legend strip below it whose colour scale runs from the map's lowest colour to its highest.
TEST(Heatmap, FigureAddsALegendBelowTheFrameAndMarksAnnotatedPositions) {
  cv::Mat hm(90, 160, CV_32FC1);
  for (int r = 0; r < hm.rows; ++r)
    for (int c = 0; c < hm.cols; ++c)
      hm.at<float>(r, c) = std::exp(-(std::pow(c - 100.0, 2) + std::pow(r - 40.0, 2)) / 400.0f);
  const cv::Mat rgb(360, 640, CV_8UC3, cv::Scalar(90, 60, 50));
  const std::vector<cv::Point2d> tips{{400, 160}, {410, 170}};
  const std::vector<bool> bridged{false, true};
  const cv::Mat plain = render_overlay(hm, rgb, tips, bridged);
  FigureLegend legend;
  legend.tips = "2 tips: test";
  const cv::Mat fig = render_figure(hm, rgb, tips, bridged, legend);
  ASSERT_EQ(fig.type(), CV_8UC3);
  ASSERT_EQ(fig.cols, rgb.cols);
  ASSERT_GT(fig.rows, rgb.rows + 20);
  EXPECT_EQ(cv::norm(fig(cv::Rect(0, 0, rgb.cols, rgb.rows)), plain, cv::NORM_INF), 0.0);
  // The colour scale: JET's dark blue at its left end, dark red at its right, both in the strip.
  const cv::Mat strip = fig(cv::Rect(0, rgb.rows, fig.cols, fig.rows - rgb.rows));
  cv::Mat ramp(1, 256, CV_8UC1), jet;
  for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = static_cast<uchar>(i);
  cv::applyColorMap(ramp, jet, cv::COLORMAP_JET);
  for (const int end : {0, 252}) {
    int hits = 0;
    for (int i = end; i < end + 4; ++i) {
      const cv::Vec3b bgr = jet.at<cv::Vec3b>(0, i);
      cv::Mat hit;
      cv::inRange(strip, cv::Vec3b(bgr[2], bgr[1], bgr[0]), cv::Vec3b(bgr[2], bgr[1], bgr[0]), hit);
      hits += cv::countNonZero(hit);  // the figure is RGB
    }
    EXPECT_GE(hits, 5) << "colours " << end << "-" << end + 3;
  }
  // Annotated positions are drawn on the frame, and only there.
  legend.truth_px = {{200, 100}};
  const cv::Mat marked = render_figure(hm, rgb, tips, bridged, legend);
  ASSERT_EQ(marked.cols, fig.cols);
  const cv::Rect near_truth(180, 80, 41, 41);
  EXPECT_GT(cv::norm(marked(near_truth), fig(near_truth), cv::NORM_INF), 0.0);
  const cv::Rect far_away(500, 280, 100, 60);
  EXPECT_EQ(cv::norm(marked(far_away), fig(far_away), cv::NORM_INF), 0.0);
  EXPECT_THROW(render_figure(cv::Mat(), rgb, tips, bridged, legend), std::invalid_argument);
}

// A frame too narrow for the legend (a 32-px sequence, say) is drawn enlarged by a whole factor:
// the figure's frame part is the overlay of the enlarged frame, marks moved with its pixels.
TEST(Heatmap, FigureOfASmallFrameIsEnlargedByAWholeFactor) {
  cv::Mat hm(16, 16, CV_32FC1);
  for (int r = 0; r < hm.rows; ++r)
    for (int c = 0; c < hm.cols; ++c)
      hm.at<float>(r, c) = std::exp(-(std::pow(c - 10.0, 2) + std::pow(r - 5.0, 2)) / 8.0f);
  cv::Mat rgb(24, 40, CV_8UC3, cv::Scalar(90, 60, 50));
  rgb.at<cv::Vec3b>(3, 7) = cv::Vec3b(255, 0, 0);
  const std::vector<cv::Point2d> tips{{20, 12}};
  const std::vector<bool> bridged{false};
  FigureLegend legend;
  legend.tips = "1 tip: test";
  legend.truth_px = {{4, 4}};
  const int k = (kMinFigureWidth + rgb.cols - 1) / rgb.cols;  // 12
  const cv::Mat fig = render_figure(hm, rgb, tips, bridged, legend);
  ASSERT_EQ(fig.cols, k * rgb.cols);
  ASSERT_GE(fig.cols, kMinFigureWidth);
  ASSERT_GT(fig.rows, k * rgb.rows);
  cv::Mat big;
  cv::resize(rgb, big, {}, k, k, cv::INTER_NEAREST);
  const cv::Point2d tip_big((20 + 0.5) * k - 0.5, (12 + 0.5) * k - 0.5);
  const cv::Mat plain = render_overlay(hm, big, {tip_big}, bridged);
  const cv::Mat top = fig(cv::Rect(0, 0, big.cols, big.rows));
  // Away from the annotated position's marker, the frame part is exactly that overlay ...
  const cv::Rect away(big.cols / 2, 0, big.cols / 2, big.rows);
  EXPECT_EQ(cv::norm(top(away), plain(away), cv::NORM_INF), 0.0);
  // ... and the marker sits on the enlarged position of (4, 4).
  const cv::Point truth_big(cvRound(4.5 * k - 0.5), cvRound(4.5 * k - 0.5));
  EXPECT_GT(cv::norm(top(cv::Rect(truth_big.x - 8, truth_big.y - 8, 17, 17)),
                     plain(cv::Rect(truth_big.x - 8, truth_big.y - 8, 17, 17)), cv::NORM_INF),
            0.0);
  // Frames at least kMinFigureWidth wide keep their size (the test above: 640 px).
  EXPECT_EQ(render_figure(hm, cv::Mat(30, kMinFigureWidth, CV_8UC3), {}, {}, legend).cols,
            kMinFigureWidth);
}

// A tall narrow frame is enlarged no further than kMaxFigureFrameHeight rows; the figure keeps the
// legend's width, the frame at its left and the rest of the rows background.
TEST(Heatmap, FigureOfATallNarrowFrameIsCappedAndPadded) {
  const cv::Mat hm(16, 16, CV_32FC1, cv::Scalar(0.5f));
  const cv::Mat rgb(1500, 6, CV_8UC3, cv::Scalar(90, 60, 50));
  FigureLegend legend;
  legend.tips = "0 tips: test";
  const cv::Mat fig = render_figure(hm, rgb, {}, {}, legend);
  const int k = kMaxFigureFrameHeight / rgb.rows;  // 2, not the 80 the width alone would ask
  ASSERT_EQ(k, 2);
  ASSERT_EQ(fig.cols, kMinFigureWidth);
  ASSERT_GT(fig.rows, k * rgb.rows);
  ASSERT_LT(fig.rows, k * rgb.rows + 200);
  cv::Mat big;
  cv::resize(rgb, big, {}, k, k, cv::INTER_NEAREST);
  const cv::Mat plain = render_overlay(hm, big, {}, {});
  EXPECT_EQ(cv::norm(fig(cv::Rect(0, 0, big.cols, big.rows)), plain, cv::NORM_INF), 0.0);
  const cv::Mat right = fig(cv::Rect(big.cols, 0, fig.cols - big.cols, big.rows));
  EXPECT_EQ(cv::norm(right, cv::Mat(right.size(), CV_8UC3, cv::Scalar::all(30)), cv::NORM_INF),
            0.0);
}
