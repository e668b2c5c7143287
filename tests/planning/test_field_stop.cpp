// The circular field stop: fitted on generated laparoscope-like frames (known circle), refused
// where there is none, and used by the distal tip rule so that an instrument entering through the
// circle is measured from there and not from the image border. On the shared real frames (when
// present) it reports what it finds.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "lapfov/planning/field_stop.hpp"
#include "lapfov/planning/tip_track.hpp"

namespace fs = std::filesystem;
using namespace lapfov::planning;

namespace {

// Textured tissue inside a circle, black vignette (with sensor noise) outside; `dark_blob` puts a
// dark region against the circle's edge, as dark tissue does in some frames.
cv::Mat scope_frame(cv::Size size, cv::Point2d c, double r, unsigned seed, bool dark_blob) {
  std::mt19937 rng(seed);
  cv::Mat f(size, CV_8UC3);
  cv::randu(f, cv::Scalar(90, 40, 30), cv::Scalar(230, 140, 120));
  cv::GaussianBlur(f, f, cv::Size(7, 7), 0);
  if (dark_blob)
    cv::circle(f, cv::Point(cvRound(c.x - r + 20), cvRound(c.y)), 40, {15, 10, 10}, -1);
  cv::Mat outside(size, CV_8UC1, cv::Scalar(255));
  cv::circle(outside, cv::Point(cvRound(c.x * 16), cvRound(c.y * 16)), cvRound(r * 16),
             cv::Scalar(0), -1, cv::LINE_8, 4);
  cv::Mat noise(size, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(12));
  noise.copyTo(f, outside);
  return f;
}

}  // namespace

TEST(FieldStop, FitsTheCircleOfGeneratedFrames) {
  const cv::Size size(640, 360);
  // Cut by the top and bottom of the frame (as in Cholec80 / CholecSeg8k), and wholly inside.
  for (const auto& [c, r] : {std::pair<cv::Point2d, double>{{318.5, 181.0}, 292.0},
                             std::pair<cv::Point2d, double>{{300.0, 170.0}, 150.0}}) {
    std::vector<cv::Mat> frames;
    for (unsigned k = 0; k < 4; ++k) frames.push_back(scope_frame(size, c, r, k, k == 0));
    const auto stop = detect_field_stop(frames);
    ASSERT_TRUE(stop) << "r " << r;
    EXPECT_LT(cv::norm(stop->centre_px - c), 1.0) << stop->centre_px;
    EXPECT_NEAR(stop->radius_px, r, 1.0);
    EXPECT_LT(stop->rms_px, 1.0);
    // One frame with dark tissue at the edge alone still fits (the robust band drops the dent).
    const auto one = detect_field_stop({frames[0]});
    ASSERT_TRUE(one);
    EXPECT_LT(cv::norm(one->centre_px - c), 2.0);
    EXPECT_NEAR(one->radius_px, r, 2.0);
  }
}

TEST(FieldStop, NoneWhereThereIsNoCircle) {
  const cv::Size size(640, 360);
  cv::Mat full(size, CV_8UC3);
  cv::randu(full, cv::Scalar(90, 40, 30), cv::Scalar(230, 140, 120));
  EXPECT_FALSE(detect_field_stop({full}));  // bright to the border: no vignette
  cv::Mat bars = full.clone();
  bars(cv::Rect(0, 0, 640, 40)).setTo(0);
  bars(cv::Rect(0, 320, 640, 40)).setTo(0);
  EXPECT_FALSE(detect_field_stop({bars}));  // letterbox bars are straight, not a circle
  EXPECT_FALSE(detect_field_stop({cv::Mat::zeros(size, CV_8UC3)}));  // all dark
  EXPECT_THROW(detect_field_stop({}), std::invalid_argument);
  EXPECT_THROW(detect_field_stop({full, cv::Mat::zeros(10, 10, CV_8UC3)}), std::invalid_argument);
}

TEST(FieldStop, DistanceToTheViewEdge) {
  const cv::Size s(640, 360);
  const FieldStop stop{{320, 180}, 290, 0, 0, 0};
  EXPECT_DOUBLE_EQ(distance_to_view_edge({320, 5}, s, std::nullopt), 5.0);  // image border
  EXPECT_DOUBLE_EQ(distance_to_view_edge({320, 5}, s, stop), 5.0);    // circle leaves the frame
  EXPECT_DOUBLE_EQ(distance_to_view_edge({40, 180}, s, stop), 10.0);  // the circle is nearer
  EXPECT_DOUBLE_EQ(distance_to_view_edge({5, 180}, s, stop), 0.0);    // in the vignette
}

// An instrument entering through the left of the circle, its tip up near the top border: the
// image-border rule takes the tip for the entry (it is nearer the border) and answers the shaft
// end; measured from the field stop, the tip is the distal end.
TEST(FieldStop, DistalTipIsMeasuredFromTheCircle) {
  const cv::Size size(640, 360);
  const cv::Point2d c(320, 180);
  const double r = 290;
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1), inside = mask.clone();
  cv::line(mask, {0, 160}, {200, 14}, cv::Scalar(1), 12);
  cv::circle(inside, c, static_cast<int>(r), cv::Scalar(1), -1);
  mask &= inside;  // the segmenter sees nothing in the vignette
  std::vector<cv::Mat> frames;
  for (unsigned k = 0; k < 3; ++k) frames.push_back(scope_frame(size, c, r, k, false));
  const auto stop = detect_field_stop(frames);
  ASSERT_TRUE(stop);
  const cv::Point2d tip(200, 14);
  const auto with = distal_tip_point(mask, stop);
  const auto without = distal_tip_point(mask);
  ASSERT_TRUE(with && without);
  EXPECT_LT(cv::norm(with->px - tip), 8.0) << with->px;
  EXPECT_GT(cv::norm(without->px - tip), 150.0) << without->px;  // the shaft end instead
  // The tracker's kDistal rule uses the same field stop, and forgets it on reset().
  TipTrackOptions opt;
  opt.rule = TipRule::kDistal;
  opt.max_bridge_frames = 0;
  TipTracker t(opt);
  t.set_field_stop(stop);
  const TipObservation o = t.update_mask(frames[0], mask);
  ASSERT_EQ(o.source, TipSource::kSegmenter);
  EXPECT_LT(cv::norm(o.px - tip), 8.0);
  t.reset();
  EXPECT_GT(cv::norm(t.update_mask(frames[0], mask).px - tip), 150.0);
}

// Every instrument's tip with a minimal distance to the view's edge: an instrument entering at the
// left keeps its tip; a speck against the top border and one against the circle (their far ends
// on the edge: no instrument ends there) give none. Measured from the circle where there is one.
TEST(FieldStop, TipsOnTheEdgeOfTheViewAreDropped) {
  const cv::Size size(640, 360);
  const FieldStop stop{{320, 180}, 290, 0, 0, 0};
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1), inside = mask.clone();
  cv::line(mask, {0, 200}, {300, 220}, cv::Scalar(1), 14);     // the instrument
  cv::rectangle(mask, {400, 0}, {440, 9}, cv::Scalar(1), -1);  // a speck at the top border
  cv::circle(mask, {604, 180}, 5, cv::Scalar(1), -1);          // a speck at the circle's rim
  cv::circle(inside, {320, 180}, 290, cv::Scalar(1), -1);
  mask &= inside;
  const int min_area = 40;
  const auto all = distal_tip_points(mask, min_area, stop);
  ASSERT_EQ(all.size(), 3u);  // without the margin each gives a "tip"
  const auto kept = distal_tip_points(mask, min_area, stop, 15.0);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_LT(cv::norm(kept[0].px - cv::Point2d(300, 220)), 10.0) << kept[0].px;
  // The margin is measured to the edge of the view: against the image border alone, the speck at
  // the rim lies 30 px inside the image and counts as a tip.
  EXPECT_EQ(distal_tip_points(mask, min_area, std::nullopt, 15.0).size(), 2u);
  EXPECT_EQ(distal_tip_points(mask, min_area, stop, 0.0).size(), 3u);  // 0 = keep every tip
}

// What it does on the shared real frames: the field stop of CholecSeg8k video01 (20 frames) and
// of video3.mp4 (its first 25 frames), and where the two distal rules differ on video01's
// ground-truth instrument masks. Skips when the data folder is absent.
TEST(FieldStop, RealFrames) {
  const fs::path real = fs::path(LAPFOV_SHARED_DIR) / "data" / "real";
  const fs::path set = real / "cholecseg8k_video01";
  if (!fs::is_directory(set / "images")) GTEST_SKIP() << "no " << set << " (shared real data)";
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(set / "images")) images.push_back(e.path());
  std::sort(images.begin(), images.end());
  std::vector<cv::Mat> frames;
  for (const auto& p : images) {
    cv::Mat bgr = cv::imread(p.string()), rgb;
    ASSERT_FALSE(bgr.empty()) << p;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    frames.push_back(rgb);
  }
  const auto stop = detect_field_stop(frames);
  ASSERT_TRUE(stop) << "video01: no field stop found";
  std::printf(
      "video01 (%d frames %dx%d): centre (%.1f, %.1f) radius %.1f px, rms %.2f px, %d of "
      "%d boundary points\n",
      static_cast<int>(frames.size()), frames[0].cols, frames[0].rows, stop->centre_px.x,
      stop->centre_px.y, stop->radius_px, stop->rms_px, stop->inliers, stop->boundary_points);
  EXPECT_LT(stop->rms_px, 2.0);
  // Per-frame fits agree with the all-frames fit.
  double worst = 0.0;
  int fitted = 0;
  for (const auto& f : frames)
    if (const auto one = detect_field_stop({f})) {
      ++fitted;
      worst = std::max({worst, cv::norm(one->centre_px - stop->centre_px),
                        std::abs(one->radius_px - stop->radius_px)});
    }
  std::printf("video01 single-frame fits: %d of %d, worst centre/radius deviation %.1f px\n",
              fitted, static_cast<int>(frames.size()), worst);
  EXPECT_EQ(fitted, static_cast<int>(frames.size()));  // every frame alone finds the circle
  EXPECT_LT(worst, 8.0);                               // and agrees with the 20-frame fit
  int differ = 0, with_tool = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    const cv::Mat m =
        cv::imread((set / "masks" / images[i].filename()).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(m.empty());
    const auto a = distal_tip_point(m), b = distal_tip_point(m, stop);
    if (!a) continue;
    ++with_tool;
    const double d = cv::norm(a->px - b->px);
    if (d > 5.0) {
      ++differ;
      std::printf("  %s: border rule (%.0f, %.0f), field-stop rule (%.0f, %.0f): %.0f px apart\n",
                  images[i].filename().c_str(), a->px.x, a->px.y, b->px.x, b->px.y, d);
    }
  }
  std::printf("video01: the rules differ by > 5 px on %d of %d frames with an instrument\n", differ,
              with_tool);
  EXPECT_GT(with_tool, 0);
  EXPECT_LE(differ, 2);  // the circle runs near the border where video01's instruments enter
  cv::VideoCapture cap((real / "video3.mp4").string());
  ASSERT_TRUE(cap.isOpened()) << real / "video3.mp4";
  std::vector<cv::Mat> clip;
  cv::Mat bgr, rgb;
  while (clip.size() < 25 && cap.read(bgr)) {
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    clip.push_back(rgb.clone());
  }
  const auto s3 = detect_field_stop(clip);
  ASSERT_TRUE(s3) << "video3: no field stop found";
  EXPECT_LT(s3->rms_px, 2.0);
  std::printf("video3 (%d frames %dx%d): centre (%.1f, %.1f) radius %.1f px, rms %.2f px\n",
              static_cast<int>(clip.size()), clip[0].cols, clip[0].rows, s3->centre_px.x,
              s3->centre_px.y, s3->radius_px, s3->rms_px);
}

// The fitter takes the frames one at a time and gives detect_field_stop's fit over all of them
// exactly; a frame of another size or type is refused, and no frame is an error.
TEST(FieldStop, FitterGivesTheSameFitFrameByFrame) {
  const cv::Size size(640, 360);
  std::vector<cv::Mat> frames;
  for (unsigned k = 0; k < 4; ++k)
    frames.push_back(scope_frame(size, {318.5, 181.0}, 292.0, k, k == 1));
  FieldStopFitter fitter;
  EXPECT_THROW(fitter.fit(), std::invalid_argument);
  for (const cv::Mat& f : frames) fitter.add(f);
  EXPECT_EQ(fitter.frames(), 4);
  const auto a = fitter.fit(), b = detect_field_stop(frames);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->centre_px, b->centre_px);
  EXPECT_EQ(a->radius_px, b->radius_px);
  EXPECT_THROW(fitter.add(cv::Mat(100, 100, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(fitter.add(cv::Mat(size, CV_8UC1)), std::invalid_argument);
  fitter.clear();
  EXPECT_EQ(fitter.frames(), 0);
}

// The --field-stop N check build_heatmap, deploy and TipStep share.
TEST(FieldStop, FrameCountIsCheckedOnceForEveryTool) {
  EXPECT_NO_THROW(lapfov::planning::check_field_stop_frames(0, false));
  EXPECT_NO_THROW(
      lapfov::planning::check_field_stop_frames(lapfov::planning::kMaxFieldStopFrames, true));
  EXPECT_THROW(lapfov::planning::check_field_stop_frames(-1, true), std::invalid_argument);
  EXPECT_THROW(
      lapfov::planning::check_field_stop_frames(lapfov::planning::kMaxFieldStopFrames + 1, true),
      std::invalid_argument);
  EXPECT_THROW(lapfov::planning::check_field_stop_frames(10, false), std::invalid_argument);
}
