// The optimal view generator on hand-made maps: the reward rule against a brute-force reference,
// criterion 1 with hysteresis, the target depth rule, and rejected heatmaps.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "lapfov/planning/view_generator.hpp"

using namespace lapfov::planning;

namespace {
// A plateau disc of radius r (value 1) on zero, WxH.
cv::Mat disc_map(cv::Size s, cv::Point c, int r) {
  cv::Mat m = cv::Mat::zeros(s, CV_32FC1);
  cv::circle(m, c, r, cv::Scalar(1.0), cv::FILLED, cv::LINE_8);
  return m;
}
}  // namespace

TEST(ViewGenerator, OutsideGoesToNearestPixelAboveThePercentile) {
  const cv::Size s(64, 48);
  const cv::Point c(44, 14);
  const cv::Mat m = disc_map(s, c, 9);  // ~250 px > 5% of 3072, so Q0.95 lies on the plateau
  ViewGeneratorOptions o;
  o.w2 = -0.05;
  ViewGenerator gen(m, s, o);
  const cv::Point2f tip(6.0f, 40.0f);
  const TargetResult t = gen.compute_target(tip);
  const TargetResult ref = reference_target(gen.heatmap(), tip, o);
  EXPECT_EQ(t.target_px, ref.target_px);
  EXPECT_FLOAT_EQ(t.reward_quantile, ref.reward_quantile);
  EXPECT_EQ(t.num_candidates, ref.num_candidates);
  // By hand: candidates are the plateau pixels nearest the tip, and the target is the plateau
  // pixel closest to the tip.
  double best = 1e9;
  cv::Point expect;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      if (m.at<float>(y, x) > 0.5f && std::hypot(x - tip.x, y - tip.y) < best) {
        best = std::hypot(x - tip.x, y - tip.y);
        expect = {x, y};
      }
  EXPECT_EQ(t.target_px, expect);
  EXPECT_GT(t.reward, t.reward_quantile);
  const ViewDecision d = gen.update(tip);
  EXPECT_TRUE(d.valid);
  EXPECT_EQ(d.mode, ViewMode::kMove);
  EXPECT_TRUE(d.new_target);
  EXPECT_EQ(cv::Point(d.target_px), expect);
}

TEST(ViewGenerator, MatchesReferenceOnSmoothMapsAndManyTips) {
  const cv::Size s(80, 64);
  cv::Mat m(s, CV_32FC1);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      m.at<float>(y, x) = std::exp(-(std::pow(x - 50.0, 2) / 200 + std::pow(y - 20.0, 2) / 120)) +
                          0.6f * std::exp(-(std::pow(x - 15.0, 2) + std::pow(y - 50.0, 2)) / 90);
  for (double w2 : {0.0, -0.3, -1.0, -5.0}) {
    ViewGeneratorOptions o;
    o.w2 = w2;
    ViewGenerator gen(m, s, o);
    for (int i = 0; i < 40; ++i) {
      const cv::Point2f tip(3.3f + 1.9f * i, 60.0f - 1.4f * i);
      const TargetResult t = gen.compute_target(tip);
      const TargetResult ref = reference_target(gen.heatmap(), tip, o);
      ASSERT_EQ(t.target_px, ref.target_px) << "w2 " << w2 << " tip " << tip;
      ASSERT_FLOAT_EQ(t.reward_quantile, ref.reward_quantile);
    }
  }
}

TEST(ViewGenerator, InsideRegionHoldsWithHysteresis) {
  const cv::Size s(100, 80);
  const cv::Mat m = disc_map(s, {50, 40}, 12);  // region = the plateau (top 5%: ~450 of 8000 px)
  ViewGeneratorOptions o;
  o.hysteresis_diag = 0.05;  // 6.4 px
  ViewGenerator gen(m, s, o);
  ASSERT_TRUE(gen.in_region({50, 40}));
  ASSERT_FALSE(gen.in_region({10, 10}));
  // Tip inside: hold, target = tip, so the image error and the camera motion are zero.
  for (const cv::Point2f tip : {cv::Point2f(50, 40), cv::Point2f(55, 44), cv::Point2f(42, 35)}) {
    const ViewDecision d = gen.update(tip);
    EXPECT_EQ(d.mode, ViewMode::kHold);
    EXPECT_FALSE(d.new_target);
    EXPECT_EQ(d.target_px, tip);
  }
  // Just outside the region but inside the hysteresis band: still no new target.
  const cv::Point2f band(50.0f + 12.0f + 4.0f, 40.0f);
  ASSERT_GT(gen.distance_to_region(band), 0.0f);
  ASSERT_LT(gen.distance_to_region(band), 6.4f);
  EXPECT_EQ(gen.update(band).mode, ViewMode::kHold);
  // Clearly out: a new target on the plateau edge towards the tip.
  const cv::Point2f out(85.0f, 40.0f);
  const ViewDecision d = gen.update(out);
  EXPECT_EQ(d.mode, ViewMode::kMove);
  EXPECT_TRUE(d.new_target);
  EXPECT_TRUE(gen.in_region(d.target_px));
  EXPECT_NEAR(d.target_px.x, 62.0f, 1.0f);
  EXPECT_NEAR(d.target_px.y, 40.0f, 1.0f);
  // A fresh generator (not holding) does not hold in the band: hysteresis, not a wider region.
  ViewGenerator fresh(m, s, o);
  EXPECT_EQ(fresh.update(band).mode, ViewMode::kMove);
  // Arriving back in the region: hold again.
  EXPECT_EQ(gen.update({60.0f, 40.0f}).mode, ViewMode::kHold);
}

TEST(ViewGenerator, ArrivingAtATargetOutsideTheRegionHolds) {
  // With a heavy moving cost the chosen target can lie outside the top-5% region; reaching it
  // must still stop the camera.
  const cv::Size s(100, 80);
  cv::Mat m(s, CV_32FC1);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      m.at<float>(y, x) = std::exp(-(std::pow(x - 80.0, 2) + std::pow(y - 40.0, 2)) / 800.0);
  ViewGeneratorOptions o;
  o.w2 = -8.0;
  ViewGenerator gen(m, s, o);
  const ViewDecision d = gen.update({10.0f, 40.0f});
  ASSERT_EQ(d.mode, ViewMode::kMove);
  ASSERT_FALSE(gen.in_region(d.target_px));
  EXPECT_EQ(gen.update(d.target_px + cv::Point2f(0.5f, 0.0f)).mode, ViewMode::kHold);
  EXPECT_EQ(gen.update(d.target_px + cv::Point2f(1.5f, 1.0f)).mode, ViewMode::kHold);
}

TEST(ViewGenerator, NonFiniteTipIsInvalidNotACrash) {
  ViewGenerator gen(disc_map({40, 30}, {20, 15}, 6), {40, 30});
  const ViewDecision d = gen.update({NAN, 3.0f});
  EXPECT_FALSE(d.valid);
  EXPECT_EQ(d.mode, ViewMode::kHold);
}

TEST(ViewGenerator, HeatmapIsResizedToTheCameraOnce) {
  const cv::Mat m = disc_map({64, 48}, {44, 14}, 9);
  ViewGenerator gen(m, {320, 240});
  EXPECT_EQ(gen.heatmap().size(), cv::Size(320, 240));
  double mx = 0.0;
  cv::minMaxLoc(gen.heatmap(), nullptr, &mx);
  EXPECT_FLOAT_EQ(static_cast<float>(mx), 1.0f);
  EXPECT_TRUE(gen.in_region({44.0f * 5, 14.0f * 5}));
}

TEST(ViewGenerator, RejectsBadHeatmapsAndOptions) {
  const cv::Size cam(320, 256);
  cv::Mat nan_map = disc_map({64, 48}, {30, 20}, 5);
  nan_map.at<float>(3, 3) = NAN;
  EXPECT_THROW(ViewGenerator(nan_map, cam), std::invalid_argument);
  EXPECT_THROW(ViewGenerator(cv::Mat(), cam), std::invalid_argument);
  EXPECT_THROW(ViewGenerator(cv::Mat::ones(1, 64, CV_32FC1), cam), std::invalid_argument);
  EXPECT_THROW(ViewGenerator(cv::Mat::zeros(48, 64, CV_32FC1), cam), std::invalid_argument);
  EXPECT_THROW(ViewGenerator(cv::Mat::ones(48, 64, CV_32FC3), cam), std::invalid_argument);
  EXPECT_THROW(ViewGenerator(-cv::Mat::ones(48, 64, CV_32FC1), cam), std::invalid_argument);
  ViewGeneratorOptions o;
  o.w2 = 0.5;  // a positive moving "cost" would reward moving away
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.quantile = 1.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(TargetDepth, InsideIntervalNoError) {
  const TargetDepthOptions o;  // [0.08, 0.12] m
  for (double d : {0.08, 0.095, 0.1, 0.12}) {
    EXPECT_EQ(depth_error_m(d, o), 0.0) << d;
    EXPECT_EQ(target_depth_m(d, o), d);
  }
  EXPECT_NEAR(depth_error_m(0.15, o), 0.03, 1e-12);   // too far: positive error, move in
  EXPECT_NEAR(depth_error_m(0.05, o), -0.03, 1e-12);  // too close: negative, back off
  EXPECT_EQ(target_depth_m(0.15, o), 0.12);
  TargetDepthOptions bad;
  bad.min_depth_m = 0.13;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}
