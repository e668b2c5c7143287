// The online tip step on ground-truth masks: the gate keeps the lock against a stray blob,
// rejects a jump, re-acquires, and the depth is the median inside the mask.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "lapfov/data/errors.hpp"
#include "lapfov/runtime/tip_step.hpp"

using namespace lapfov;

namespace {
data::SourceFrame frame_with(std::initializer_list<std::pair<cv::Point, int>> blobs,
                             float depth = 0.1f) {
  data::SourceFrame f;
  f.rgb = cv::Mat(256, 320, CV_8UC3, cv::Scalar(90, 60, 50));
  f.gt_tip_mask = cv::Mat::zeros(256, 320, CV_8UC1);
  for (const auto& [c, r] : blobs) cv::circle(f.gt_tip_mask, c, r, cv::Scalar(1), cv::FILLED);
  f.gt_depth = cv::Mat(256, 320, CV_32FC1, cv::Scalar(depth));
  return f;
}
runtime::TipStepOptions gt_options(double gate_px) {
  runtime::TipStepOptions o = runtime::TipStepOptions::online(gate_px, {320, 256}, 3);
  o.gt_mask = o.gt_depth = true;
  return o;
}
}  // namespace

TEST(TipStep, GatesAJumpKeepsTheLockAndReacquires) {
  runtime::TipStep step(gt_options(40.0), nullptr, nullptr);
  runtime::TipResult r = step.process(frame_with({{{100, 100}, 6}}));
  ASSERT_TRUE(r.found);
  EXPECT_NEAR(r.px.x, 100, 0.5);
  EXPECT_NEAR(r.depth_m, 0.1, 1e-6);
  // A larger stray blob far away: the tool near the lock wins.
  r = step.process(frame_with({{{110, 104}, 6}, {{250, 200}, 25}}));
  ASSERT_TRUE(r.found);
  EXPECT_NEAR(r.px.x, 110, 0.5);
  // The tool alone, 150 px away: rejected twice (gated), then re-acquired.
  const data::SourceFrame far = frame_with({{{250, 200}, 6}});
  r = step.process(far);
  EXPECT_FALSE(r.found);
  EXPECT_TRUE(r.gated);
  EXPECT_FALSE(step.process(far).found);
  r = step.process(far);
  EXPECT_TRUE(r.found);
  EXPECT_NEAR(r.px.x, 250, 0.5);
}

TEST(TipStep, NoGateTakesTheLargestComponentEveryFrame) {
  runtime::TipStep step(gt_options(0.0), nullptr, nullptr);
  step.process(frame_with({{{100, 100}, 6}}));
  const runtime::TipResult r = step.process(frame_with({{{110, 104}, 6}, {{250, 200}, 25}}));
  ASSERT_TRUE(r.found);
  EXPECT_NEAR(r.px.x, 250, 0.5);
}

TEST(TipStep, EmptyMaskAndMissingTruthAndModels) {
  runtime::TipStep step(gt_options(40.0), nullptr, nullptr);
  const runtime::TipResult r = step.process(frame_with({}));
  EXPECT_FALSE(r.found);
  EXPECT_FALSE(r.gated);
  data::SourceFrame bare;
  bare.rgb = cv::Mat(256, 320, CV_8UC3, cv::Scalar(0));
  EXPECT_THROW(step.process(bare), data::DataError);
  runtime::TipStepOptions models = runtime::TipStepOptions::online(40.0, {320, 256});
  EXPECT_THROW(runtime::TipStep(models, nullptr, nullptr), std::invalid_argument);
  EXPECT_THROW(runtime::TipStepOptions::online(-1.0, {320, 256}), std::invalid_argument);
}
