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

// --field-stop N online: the first N frames are measured from the image border; then the video's
// circle, fitted on them, is where instruments enter. An instrument entering through the left of
// the circle with its tip near the top border: the border rule answers the shaft's end, the field
// stop the tip (as FieldStop.DistalTipIsMeasuredFromTheCircle, through the step deploy runs).
TEST(TipStep, FieldStopIsFittedOnTheFirstFramesThenUsed) {
  const cv::Size size(640, 360);
  const cv::Point centre(320, 180);
  const int radius = 290;
  auto scope_frame = [&](unsigned seed) {
    data::SourceFrame f;
    f.rgb = cv::Mat(size, CV_8UC3);
    cv::theRNG().state = seed;
    cv::randu(f.rgb, cv::Scalar(90, 40, 30), cv::Scalar(230, 140, 120));
    cv::Mat outside(size, CV_8UC1, cv::Scalar(255));
    cv::circle(outside, centre, radius, cv::Scalar(0), cv::FILLED);
    f.rgb.setTo(cv::Scalar(5, 5, 5), outside);
    f.gt_tip_mask = cv::Mat::zeros(size, CV_8UC1);
    cv::line(f.gt_tip_mask, {0, 160}, {200, 14}, cv::Scalar(1), 12);
    f.gt_tip_mask.setTo(0, outside);  // the segmenter sees nothing in the vignette
    f.gt_depth = cv::Mat(size, CV_32FC1, cv::Scalar(0.1f));
    return f;
  };
  // deploy's default gate: the tip's move from the shaft's end to the real tip when the rule
  // changes is no jump of the instrument (the lock is dropped at the fit).
  runtime::TipStepOptions o = runtime::TipStepOptions::online(40.0, size);
  o.gt_mask = o.gt_depth = true;
  o.track.rule = planning::TipRule::kDistal;
  o.field_stop_frames = 3;
  runtime::TipStep step(o, nullptr, nullptr);
  const cv::Point2d tip(200, 14);
  for (unsigned k = 0; k < 2; ++k) {  // before the fit: from the border (the shaft's end)
    const runtime::TipResult r = step.process(scope_frame(k));
    ASSERT_TRUE(r.found);
    EXPECT_GT(cv::norm(r.px - tip), 150.0) << r.px;
    EXPECT_FALSE(step.field_stop_fitted());
  }
  runtime::TipResult r = step.process(scope_frame(2));  // the third frame: fitted, and used
  ASSERT_TRUE(step.field_stop_fitted());
  ASSERT_TRUE(r.found) << "gated: " << r.gated;
  ASSERT_TRUE(step.field_stop());
  EXPECT_NEAR(step.field_stop()->radius_px, radius, 3.0);
  EXPECT_LT(cv::norm(r.px - tip), 8.0) << r.px;
  r = step.process(scope_frame(3));
  EXPECT_LT(cv::norm(r.px - tip), 8.0) << r.px;
  step.reset();  // the next recording: fitted again on its own first frames
  EXPECT_FALSE(step.field_stop_fitted());
  EXPECT_GT(cv::norm(step.process(scope_frame(4)).px - tip), 150.0);
  runtime::TipStepOptions centroid = o;
  centroid.track.rule = planning::TipRule::kCentroid;
  EXPECT_THROW(runtime::TipStep(centroid, nullptr, nullptr), std::invalid_argument);
}
