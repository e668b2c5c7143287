// Tip tracking for the heatmap builder: plausible detections accepted, jumps and implausible blobs
// rejected, frames where the segmenter misses bridged by the CSRT tracker.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "lapfov/planning/tip_track.hpp"

using namespace lapfov::planning;

namespace {

// A textured background with a textured "instrument" patch centred on the tip.
cv::Mat render(const cv::Point2d& tip, cv::Size s = {320, 240}) {
  cv::Mat img(s, CV_8UC3);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(120 + 40 * std::sin(x * 0.05)),
                                          static_cast<uchar>(60 + 30 * std::cos(y * 0.07)),
                                          static_cast<uchar>(50 + 20 * std::sin((x + y) * 0.03)));
  const cv::Point c(cvRound(tip.x), cvRound(tip.y));
  cv::rectangle(img, c - cv::Point(60, 6), c + cv::Point(0, 6), cv::Scalar(30, 30, 35), cv::FILLED);
  cv::circle(img, c, 7, cv::Scalar(220, 220, 230), cv::FILLED);
  cv::line(img, c - cv::Point(5, 0), c + cv::Point(5, 0), cv::Scalar(20, 20, 20), 2);
  cv::line(img, c - cv::Point(0, 5), c + cv::Point(0, 5), cv::Scalar(20, 20, 20), 2);
  return img;
}

cv::Point2d path(int i) {
  return {120.0 + 2.0 * i, 110.0 + 15.0 * std::sin(i * 0.1)};
}

}  // namespace

TEST(TipTracker, AcceptsPlausibleDetections) {
  TipTracker t({});
  for (int i = 0; i < 10; ++i) {
    const TipObservation o = t.update(render(path(i)), TipDetection{path(i), 150});
    EXPECT_EQ(o.source, TipSource::kSegmenter);
    EXPECT_EQ(o.px, path(i));
  }
}

TEST(TipTracker, BridgesMissedFramesWithTheTracker) {
  TipTrackOptions opt;
  opt.max_bridge_frames = 5;
  TipTracker t(opt);
  int bridged = 0, none = 0;
  double max_err = 0.0;
  for (int i = 0; i < 30; ++i) {
    const bool seen = i < 10 || i >= 20;  // the segmenter misses frames 10..19
    const auto det = seen ? std::optional<TipDetection>(TipDetection{path(i), 150}) : std::nullopt;
    const TipObservation o = t.update(render(path(i)), det);
    if (o.source == TipSource::kTracker) {
      ++bridged;
      max_err = std::max(max_err, cv::norm(o.px - path(i)));
    }
    if (o.source == TipSource::kNone) ++none;
  }
  std::printf("bridged %d, none %d, max tracker error %.2f px\n", bridged, none, max_err);
  EXPECT_EQ(bridged, 5);  // capped at max_bridge_frames
  EXPECT_EQ(none, 5);
  EXPECT_LT(max_err, 4.0);
}

TEST(TipTracker, RejectsJumpsAndImplausibleBlobs) {
  TipTrackOptions opt;
  opt.max_bridge_frames = 0;  // isolate the gate
  opt.reacquire_after = 3;
  TipTracker t(opt);
  t.update(render(path(0)), TipDetection{path(0), 150});
  // A far-away blob for one frame (e.g. the other instrument): rejected.
  const cv::Point2d far(300, 20);
  TipObservation o = t.update(render(path(1)), TipDetection{far, 150});
  EXPECT_TRUE(o.rejected_detection);
  EXPECT_EQ(o.source, TipSource::kNone);
  o = t.update(render(path(2)), TipDetection{path(2), 150});
  EXPECT_EQ(o.source, TipSource::kSegmenter);
  // A single-pixel speck and a blob covering half the image: rejected.
  EXPECT_TRUE(t.update(render(path(3)), TipDetection{path(3), 0}).rejected_detection);
  EXPECT_TRUE(t.update(render(path(4)), TipDetection{path(4), 320 * 120}).rejected_detection);
  // The tool really moved while unseen: after reacquire_after consistent detections it is
  // accepted again.
  EXPECT_TRUE(t.update(render(far), TipDetection{far, 150}).rejected_detection);
  EXPECT_TRUE(t.update(render(far), TipDetection{far, 150}).rejected_detection);
  EXPECT_EQ(t.update(render(far), TipDetection{far, 150}).source, TipSource::kSegmenter);
}

TEST(TipTracker, JumpAllowanceGrowsWithFrameStep) {
  TipTrackOptions opt;
  opt.max_bridge_frames = 0;
  TipTracker t(opt);  // 0.1 diag per frame: 40 px at 320x240
  t.update(render({100, 100}), TipDetection{{100, 100}, 150});
  EXPECT_TRUE(t.update(render({160, 100}), TipDetection{{160, 100}, 150}, 1).rejected_detection);
  EXPECT_EQ(t.update(render({160, 100}), TipDetection{{160, 100}, 150}, 2).source,
            TipSource::kSegmenter);
}

TEST(TipTracker, BadInput) {
  TipTrackOptions opt;
  opt.max_area_frac = 0.0;
  EXPECT_THROW(TipTracker{opt}, std::invalid_argument);
  TipTracker t({});
  EXPECT_THROW(t.update(cv::Mat(), std::nullopt), std::invalid_argument);
  EXPECT_THROW(t.update(cv::Mat::zeros(10, 10, CV_8UC1), std::nullopt), std::invalid_argument);
}

TEST(DistalTip, FarEndOfAnInstrumentEnteringFromTheBorder) {
  cv::Mat mask = cv::Mat::zeros(120, 160, CV_8UC1);
  cv::line(mask, {0, 10}, {90, 70}, cv::Scalar(1), 9);         // enters at the left border
  cv::circle(mask, {150, 110}, 2, cv::Scalar(1), cv::FILLED);  // a stray speck
  const auto d = distal_tip_point(mask);
  ASSERT_TRUE(d);
  EXPECT_LT(cv::norm(d->px - cv::Point2d(90, 70)), 6.0);
  EXPECT_FALSE(distal_tip_point(cv::Mat::zeros(10, 10, CV_8UC1)));
  // Not touching the border (a partly segmented shaft): the end away from the nearest border.
  cv::Mat shaft = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::line(shaft, {8, 30}, {60, 50}, cv::Scalar(1), 5);
  EXPECT_LT(cv::norm(distal_tip_point(shaft)->px - cv::Point2d(60, 50)), 4.0);
}

// Walking along the mask: a hook's bent end is its tip (straight-line distance would take the
// bend), and two crossing instruments whose masks merge give one tip each.
TEST(DistalTip, WalksAlongTheInstrumentAndSplitsCrossingOnes) {
  cv::Mat hook = cv::Mat::zeros(120, 160, CV_8UC1);
  cv::line(hook, {50, 0}, {50, 90}, cv::Scalar(1), 5);   // shaft down from the top border
  cv::line(hook, {50, 90}, {75, 90}, cv::Scalar(1), 5);  // the bend
  cv::line(hook, {75, 90}, {75, 50}, cv::Scalar(1), 5);  // the hook's end, back up
  const auto h = distal_tip_point(hook);
  ASSERT_TRUE(h);
  EXPECT_LT(cv::norm(h->px - cv::Point2d(75, 50)), 4.0) << h->px;
  // Two shafts from the top border, crossing at about (80, 60): A ends at (130, 100), B at
  // (30, 110). One component; each part walked from its own entry.
  cv::Mat cross = cv::Mat::zeros(120, 160, CV_8UC1);
  cv::line(cross, {20, 0}, {130, 100}, cv::Scalar(1), 7);
  cv::line(cross, {140, 0}, {30, 110}, cv::Scalar(1), 5);
  const auto tips = distal_tip_points(cross, 50);
  ASSERT_EQ(tips.size(), 2u);
  std::vector<cv::Point2d> want{{130, 100}, {30, 110}};
  for (const auto& w : want) {
    double best = 1e9;
    for (const auto& t : tips) best = std::min(best, cv::norm(t.px - w));
    EXPECT_LT(best, 5.0) << "no tip near " << w;
  }
  EXPECT_GE(tips[0].area_px, tips[1].area_px);  // largest first: A is the thicker
  // A speck under the minimum area gives nothing; an empty mask gives nothing.
  cv::Mat speck = cv::Mat::zeros(50, 50, CV_8UC1);
  cv::circle(speck, {25, 25}, 2, cv::Scalar(1), cv::FILLED);
  EXPECT_TRUE(distal_tip_points(speck, 50).empty());
  EXPECT_TRUE(distal_tip_points(cv::Mat::zeros(10, 10, CV_8UC1), 1).empty());
  EXPECT_THROW(distal_tip_points(cv::Mat(), 1), std::invalid_argument);
}

// Locked on the shorter of two crossing instruments, the tracker keeps it when their masks merge
// (the merged component's longest walk is the other instrument's).
TEST(DistalTip, TrackerKeepsItsInstrumentWhenTwoMasksMerge) {
  cv::Mat a_only = cv::Mat::zeros(120, 160, CV_8UC1), both = a_only.clone();
  cv::line(a_only, {20, 0}, {130, 100}, cv::Scalar(1), 7);  // A: 149 px long
  cv::line(both, {20, 0}, {130, 100}, cv::Scalar(1), 7);
  cv::line(both, {140, 0}, {30, 110}, cv::Scalar(1), 5);  // B: 156 px, the longest walk
  const cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(90, 60, 50));
  TipTrackOptions opt;
  opt.rule = TipRule::kDistal;
  opt.max_bridge_frames = 0;
  opt.max_jump_diag_per_frame = 0;  // no gate: only the component and part choice decides
  TipTracker t(opt);
  const TipObservation first = t.update_mask(frame, a_only);
  ASSERT_EQ(first.source, TipSource::kSegmenter);
  EXPECT_LT(cv::norm(first.px - cv::Point2d(130, 100)), 5.0) << first.px;
  const TipObservation merged = t.update_mask(frame, both);
  ASSERT_EQ(merged.source, TipSource::kSegmenter);
  EXPECT_LT(cv::norm(merged.px - cv::Point2d(130, 100)), 5.0) << merged.px;
  // Unlocked, the same merged mask gives the longer instrument's end.
  TipTracker fresh(opt);
  EXPECT_LT(cv::norm(fresh.update_mask(frame, both).px - cv::Point2d(30, 110)), 5.0);
}

// The mask path (what deploy and build_heatmap both run): component choice while locked, the
// jump gate, re-acquisition, and the distal rule.
namespace {
cv::Mat blob_mask(cv::Size s, std::initializer_list<std::pair<cv::Point, int>> blobs) {
  cv::Mat m = cv::Mat::zeros(s, CV_8UC1);
  for (const auto& [c, r] : blobs) cv::circle(m, c, r, cv::Scalar(1), cv::FILLED);
  return m;
}
}  // namespace

TEST(TipTrackerMask, KeepsTheComponentNearTheLockAgainstALargerStrayBlob) {
  const cv::Size s(320, 240);
  const cv::Mat frame(s, CV_8UC3, cv::Scalar(80, 60, 50));
  TipTrackOptions opt;
  opt.max_bridge_frames = 0;
  TipTracker t(opt);
  // Lock on a lone blob at (100, 100).
  TipObservation o = t.update_mask(frame, blob_mask(s, {{{100, 100}, 6}}));
  ASSERT_EQ(o.source, TipSource::kSegmenter);
  EXPECT_NEAR(o.px.x, 100, 0.5);
  // A much larger highlight appears far away; the tool moved 5 px: the tool wins.
  o = t.update_mask(frame, blob_mask(s, {{{105, 100}, 6}, {{260, 60}, 20}}));
  ASSERT_EQ(o.source, TipSource::kSegmenter);
  EXPECT_NEAR(o.px.x, 105, 0.5);
  EXPECT_NEAR(o.px.y, 100, 0.5);
  EXPECT_GT(o.area_px, 50);
  EXPECT_LT(o.area_px, 200);  // the small blob's area, not the highlight's
  // Without the component choice the largest blob is taken, and rejected as a jump.
  opt.nearest_component = false;
  TipTracker largest(opt);
  largest.update_mask(frame, blob_mask(s, {{{100, 100}, 6}}));
  o = largest.update_mask(frame, blob_mask(s, {{{105, 100}, 6}, {{260, 60}, 20}}));
  EXPECT_EQ(o.source, TipSource::kNone);
  EXPECT_TRUE(o.rejected_detection);
}

// A lock on a stray speck (taken while the tool was unseen) is let go once the largest component
// has stayed beyond the gate for yield_to_largest_after frames; with 0 the speck keeps it.
TEST(TipTrackerMask, YieldsAStrayLockToTheLargestComponentSeenElsewhere) {
  const cv::Size s(320, 240);
  const cv::Mat frame(s, CV_8UC3, cv::Scalar(80, 60, 50));
  for (const int yield_after : {0, 3}) {
    TipTrackOptions opt;
    opt.max_bridge_frames = 0;
    opt.max_jump_diag_per_frame = 40.0 / std::hypot(320.0, 240.0);
    opt.reacquire_after = 3;
    opt.yield_to_largest_after = yield_after;
    TipTracker t(opt);
    ASSERT_EQ(t.update_mask(frame, blob_mask(s, {{{24, 43}, 3}})).source, TipSource::kSegmenter);
    const cv::Mat both = blob_mask(s, {{{24, 43}, 3}, {{200, 150}, 10}});  // the tool, 205 px off
    for (int k = 1; k <= 6; ++k) {
      const TipObservation o = t.update_mask(frame, both);
      ASSERT_EQ(o.source, TipSource::kSegmenter) << "frame " << k;
      const bool yielded = yield_after > 0 && k >= yield_after;
      EXPECT_NEAR(o.px.x, yielded ? 200 : 24, 0.5) << "yield after " << yield_after << ", " << k;
    }
  }
  TipTrackOptions bad;
  bad.yield_to_largest_after = -1;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(TipTrackerMask, RejectsAJumpThenReacquiresAfterConsecutiveRejections) {
  const cv::Size s(320, 240);
  const cv::Mat frame(s, CV_8UC3, cv::Scalar(80, 60, 50));
  TipTrackOptions opt;
  opt.max_bridge_frames = 0;
  opt.max_jump_diag_per_frame = 40.0 / std::hypot(320.0, 240.0);  // a 40 px gate
  opt.reacquire_after = 3;
  TipTracker t(opt);
  ASSERT_EQ(t.update_mask(frame, blob_mask(s, {{{100, 100}, 6}})).source, TipSource::kSegmenter);
  const cv::Mat far = blob_mask(s, {{{220, 160}, 6}});  // 134 px away
  EXPECT_EQ(t.update_mask(frame, far).source, TipSource::kNone);
  EXPECT_EQ(t.update_mask(frame, far).source, TipSource::kNone);
  const TipObservation o = t.update_mask(frame, far);  // the third in a row: the tool moved
  EXPECT_EQ(o.source, TipSource::kSegmenter);
  EXPECT_NEAR(o.px.x, 220, 0.5);
  // An empty mask gives nothing and is no rejection.
  const TipObservation e = t.update_mask(frame, cv::Mat::zeros(s, CV_8UC1));
  EXPECT_EQ(e.source, TipSource::kNone);
  EXPECT_FALSE(e.rejected_detection);
}

TEST(TipTrackerMask, DistalRuleGivesTheFarEndOfAShaftFromTheBorder) {
  const cv::Size s(320, 240);
  const cv::Mat frame(s, CV_8UC3, cv::Scalar(80, 60, 50));
  cv::Mat mask = cv::Mat::zeros(s, CV_8UC1);
  cv::line(mask, {0, 200}, {150, 120}, cv::Scalar(1), 9);  // a shaft entering at the left border
  TipTrackOptions opt;
  opt.rule = TipRule::kDistal;
  opt.max_bridge_frames = 0;
  TipTracker t(opt);
  const TipObservation o = t.update_mask(frame, mask);
  ASSERT_EQ(o.source, TipSource::kSegmenter);
  EXPECT_NEAR(o.px.x, 152, 6);
  EXPECT_NEAR(o.px.y, 120, 6);
  const auto d = distal_tip_point(mask);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->px, o.px);
  EXPECT_THROW(t.update_mask(frame, cv::Mat::zeros(10, 10, CV_8UC1)), std::invalid_argument);
}
