// Segmentation folders (bad input), tip point, per-image metrics, augmentation, model cards.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/scratch.hpp"
#include "lapfov/data/segmentation_folder.hpp"
#include "lapfov/perception/augment.hpp"
#include "lapfov/perception/model_card.hpp"
#include "lapfov/perception/seg_metrics.hpp"
#include "lapfov/perception/tip.hpp"

namespace fs = std::filesystem;
namespace ld = lapfov::data;
namespace lp = lapfov::perception;

namespace {

class TempDir {
 public:
  TempDir() {
    path_ = lapfov::testing::process_temp_dir() / ("lapfov_seg_" + std::to_string(counter_++));
    fs::remove_all(path_);
    fs::create_directories(path_ / "images");
    fs::create_directories(path_ / "masks");
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }
  void write(const std::string& id, const cv::Mat& bgr, const cv::Mat& mask) const {
    cv::imwrite((path_ / "images" / (id + ".png")).string(), bgr);
    cv::imwrite((path_ / "masks" / (id + ".png")).string(), mask);
  }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

cv::Mat disc_mask(int h, int w, cv::Point c, int r, int value = 255) {
  cv::Mat m = cv::Mat::zeros(h, w, CV_8UC1);
  cv::circle(m, c, r, cv::Scalar(value), cv::FILLED);
  return m;
}

void expect_data_error(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "expected DataError containing '" << fragment << "'";
  } catch (const ld::DataError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(SegmentationFolder, LoadsRgbAndBinaryMask) {
  TempDir d;
  cv::Mat bgr(20, 30, CV_8UC3, cv::Scalar(10, 20, 30));  // B=10, G=20, R=30
  d.write("a", bgr, disc_mask(20, 30, {10, 10}, 4));
  d.write("b", bgr, disc_mask(20, 30, {5, 5}, 2, 1));  // 0/1 masks are binary too
  ld::SegmentationFolder f(d.path().string());
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f.ids()[0], "a");
  ld::SegmentationSample s = f.load(0);
  EXPECT_EQ(s.image.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));  // RGB order in memory
  double mx = 0;
  cv::minMaxLoc(s.mask, nullptr, &mx);
  EXPECT_EQ(mx, 1.0);
  EXPECT_EQ(cv::countNonZero(f.load(1).mask), cv::countNonZero(disc_mask(20, 30, {5, 5}, 2)));
}

TEST(SegmentationFolder, EmptyFolderIsAnError) {
  TempDir d;
  expect_data_error([&] { ld::SegmentationFolder f(d.path().string()); }, "no .png image");
  expect_data_error([&] { ld::SegmentationFolder f((d.path() / "nope").string()); },
                    "does not exist");
}

TEST(SegmentationFolder, MissingMaskIsAnError) {
  TempDir d;
  cv::imwrite((d.path() / "images" / "x.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(1)));
  expect_data_error([&] { ld::SegmentationFolder f(d.path().string()); }, "missing mask");
}

TEST(SegmentationFolder, SizeMismatchIsAnError) {
  TempDir d;
  d.write("x", cv::Mat(8, 8, CV_8UC3, cv::Scalar(1)), cv::Mat::zeros(8, 9, CV_8UC1));
  ld::SegmentationFolder f(d.path().string());
  expect_data_error([&] { f.load(0); }, "differs from image size");
}

TEST(SegmentationFolder, NonBinaryMaskIsAnError) {
  TempDir d;
  cv::Mat m = disc_mask(16, 16, {8, 8}, 5);
  m.at<uchar>(0, 0) = 100;
  d.write("x", cv::Mat(16, 16, CV_8UC3, cv::Scalar(1)), m);
  ld::SegmentationFolder f(d.path().string());
  expect_data_error([&] { f.load(0); }, "not binary");
  // A colour label map is refused too.
  cv::Mat colour(4, 4, CV_8UC3, cv::Scalar(0, 0, 255));
  expect_data_error([&] { ld::binarize_mask(colour, "c.png"); }, "colour channels");
}

TEST(SegmentationFolder, CorruptPngIsAnError) {
  TempDir d;
  d.write("x", cv::Mat(8, 8, CV_8UC3, cv::Scalar(1)), cv::Mat::zeros(8, 8, CV_8UC1));
  std::ofstream((d.path() / "images" / "x.png").string(), std::ios::trunc) << "not a png";
  ld::SegmentationFolder f(d.path().string());
  expect_data_error([&] { f.load(0); }, "cannot decode image");
}

TEST(SegmentationFolder, RealCholecSegFramesWhenPresent) {
  const fs::path dir = fs::path(LAPFOV_SHARED_DIR) / "data/real/cholecseg8k_video01";
  if (!fs::exists(dir))
    GTEST_SKIP() << dir << " not present (real CholecSeg8k frames are not shipped)";
  ld::SegmentationFolder f(dir.string());
  EXPECT_EQ(f.size(), 20u);
  ld::SegmentationSample s = f.load(0);
  EXPECT_EQ(s.image.cols, 640);
  EXPECT_EQ(s.image.rows, 360);
}

TEST(TipPoint, LargestComponentCentroid) {
  cv::Mat m = disc_mask(60, 80, {20, 30}, 8);
  cv::circle(m, {70, 10}, 2, cv::Scalar(255), cv::FILLED);  // small stray blob
  const auto t = lp::tip_point(m);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(t->px.x, 20.0, 1e-9);
  EXPECT_NEAR(t->px.y, 30.0, 1e-9);
  const auto whole = lp::tip_point(m, lp::TipMode::kWholeMask);
  EXPECT_GT(whole->px.x, 20.5);  // the stray blob drags the whole-mask centroid
  EXPECT_FALSE(lp::tip_point(cv::Mat::zeros(5, 5, CV_8UC1)).has_value());
}

TEST(SegMetrics, HandCountedValues) {
  cv::Mat gt = cv::Mat::zeros(4, 4, CV_8UC1), pred = cv::Mat::zeros(4, 4, CV_8UC1);
  gt(cv::Rect(0, 0, 2, 2)).setTo(1);    // 4 px
  pred(cv::Rect(1, 0, 2, 2)).setTo(1);  // 4 px, 2 overlap
  const lp::SegImageMetrics m = lp::seg_image_metrics(pred, gt);
  EXPECT_EQ(m.tp, 2);
  EXPECT_EQ(m.fp, 2);
  EXPECT_EQ(m.fn, 2);
  EXPECT_NEAR(m.iou, 2.0 / 6, 1e-12);
  EXPECT_NEAR(m.dice, 4.0 / 8, 1e-12);
  EXPECT_NEAR(m.recall, 0.5, 1e-12);
  EXPECT_NEAR(m.precision, 0.5, 1e-12);
  // Tip point (1.5, 0.5) rounds to (2, 1)... outside gt (cols 0..1) -> miss.
  EXPECT_FALSE(m.tip_hit);
  const lp::SegImageMetrics self = lp::seg_image_metrics(gt, gt);
  EXPECT_TRUE(self.tip_hit);
  EXPECT_EQ(self.iou, 1.0);
  // No tool, nothing predicted: success everywhere.
  const cv::Mat z = cv::Mat::zeros(4, 4, CV_8UC1);
  const lp::SegImageMetrics e = lp::seg_image_metrics(z, z);
  EXPECT_EQ(e.iou, 1.0);
  EXPECT_TRUE(e.tip_hit);
  const lp::SegSummary s = lp::summarize({m, self});
  EXPECT_NEAR(s.iou.mean, (1.0 / 3 + 1) / 2, 1e-12);
  EXPECT_NEAR(s.iou.std, (1 - 1.0 / 3) / 2, 1e-12);
  EXPECT_NEAR(s.itpa, 0.5, 1e-12);
}

namespace {
// Two white discs of different sizes, both in the mask: the big one at (60, 50), the small one
// down and to the right at (105, 80), so the sign of the big-to-small vector in an output tells
// whether the draw flipped horizontally / vertically (rotation is at most 10 deg, the vector's
// angle ~34 deg, so it never changes quadrant). Both discs stay inside every warp window.
struct TwoDiscs {
  cv::Mat rgb, mask;
  TwoDiscs() : rgb(128, 160, CV_8UC3, cv::Scalar(0, 0, 0)) {
    cv::circle(rgb, {60, 50}, 15, cv::Scalar(255, 255, 255), cv::FILLED);
    cv::circle(rgb, {105, 80}, 8, cv::Scalar(255, 255, 255), cv::FILLED);
    mask = disc_mask(128, 160, {60, 50}, 15, 1);
    cv::circle(mask, {105, 80}, 8, cv::Scalar(1), cv::FILLED);
  }
};
// Centroids of the largest and second-largest mask components; false if fewer than two.
bool big_and_small(const cv::Mat& mask, cv::Point2d& big, cv::Point2d& small) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids);
  std::vector<int> ids;
  for (int i = 1; i < n; ++i) ids.push_back(i);
  if (ids.size() < 2) return false;
  std::sort(ids.begin(), ids.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });
  big = {centroids.at<double>(ids[0], 0), centroids.at<double>(ids[0], 1)};
  small = {centroids.at<double>(ids[1], 0), centroids.at<double>(ids[1], 1)};
  return true;
}
double grey_mean(const cv::Mat& rgb_f32, const cv::Mat& where) {
  cv::Mat grey;
  cv::cvtColor(rgb_f32, grey, cv::COLOR_RGB2GRAY);
  return cv::mean(grey, where)[0];
}
}  // namespace

TEST(Augment, KeepsImageAndMaskAligned) {
  const TwoDiscs in;
  constexpr int kDraws = 40;
  // Geometry only (flips, zoom, rotation, shift): after any warp the mask still covers white.
  lp::AugmentOptions opt;
  opt.brightness = opt.contrast = opt.hue_deg = 0;
  opt.gamma_min = opt.gamma_max = 1;
  opt.blur_p = 0;
  opt.noise_sigma_max = 0;
  opt.vflip_p = 0.5;
  std::mt19937_64 rng(5);
  int checked = 0, hflipped = 0, vflipped = 0, unflipped = 0;
  for (int k = 0; k < kDraws; ++k) {
    const lp::AugmentedSample a = lp::augment_sample(in.rgb, in.mask, 64, 96, opt, rng);
    ASSERT_EQ(a.image.size(), cv::Size(96, 64));
    ASSERT_EQ(a.mask.size(), cv::Size(96, 64));
    cv::Point2d big, small;
    ASSERT_TRUE(big_and_small(a.mask, big, small)) << "draw " << k << ": a disc left the window";
    EXPECT_GT(grey_mean(a.image, a.mask), 0.85) << "draw " << k;
    EXPECT_LT(grey_mean(a.image, a.mask == 0), 0.15) << "draw " << k;
    const bool hf = small.x < big.x, vf = small.y < big.y;
    hflipped += hf;
    vflipped += vf;
    unflipped += !hf && !vf;
    ++checked;
  }
  EXPECT_EQ(checked, kDraws);  // no draw skipped
  // p = 0.5 each: 40 draws see both outcomes of both flips (fixed seed; P(miss) ~ 1e-12).
  EXPECT_GT(hflipped, 0);
  EXPECT_LT(hflipped, kDraws);
  EXPECT_GT(vflipped, 0);
  EXPECT_LT(vflipped, kDraws);
  EXPECT_GT(unflipped, 0);
  // Flip probabilities 0 and 1 are obeyed on every draw.
  for (const double p : {0.0, 1.0}) {
    lp::AugmentOptions f = opt;
    f.hflip_p = f.vflip_p = p;
    int obeyed = 0;
    for (int k = 0; k < kDraws; ++k) {
      const lp::AugmentedSample a = lp::augment_sample(in.rgb, in.mask, 64, 96, f, rng);
      cv::Point2d big, small;
      ASSERT_TRUE(big_and_small(a.mask, big, small)) << "p " << p << " draw " << k;
      const bool flipped = p > 0.5;
      EXPECT_EQ(small.x < big.x, flipped) << "p " << p << " draw " << k;
      EXPECT_EQ(small.y < big.y, flipped) << "p " << p << " draw " << k;
      ++obeyed;
    }
    EXPECT_EQ(obeyed, kDraws) << "p " << p;
  }

  // Photometric jitter only (identity geometry): every draw changes the image, keeps it in
  // [0, 1] and leaves the discs brighter than the background under the mask.
  lp::AugmentOptions jit;
  jit.hflip_p = jit.vflip_p = 0;
  jit.scale_min = jit.scale_max = 1;
  jit.rotate_deg = 0;
  lp::AugmentOptions off;
  off.enabled = false;
  std::mt19937_64 unused(0);
  const lp::AugmentedSample plain = lp::augment_sample(in.rgb, in.mask, 64, 96, off, unused);
  int jittered = 0;
  for (int k = 0; k < kDraws; ++k) {
    const lp::AugmentedSample a = lp::augment_sample(in.rgb, in.mask, 64, 96, jit, rng);
    ASSERT_EQ(a.image.size(), plain.image.size());
    double lo, hi;
    cv::minMaxLoc(a.image.reshape(1), &lo, &hi);
    EXPECT_GE(lo, 0.0) << "draw " << k;
    EXPECT_LE(hi, 1.0) << "draw " << k;
    EXPECT_GT(grey_mean(a.image, a.mask), grey_mean(a.image, a.mask == 0) + 0.2) << "draw " << k;
    jittered += cv::norm(a.image, plain.image, cv::NORM_L1) / double(a.image.total()) > 1e-3;
  }
  EXPECT_EQ(jittered, kDraws);

  // Crops: every draw is crop-sized, and with crop_tip_p = 1 every window holds tip pixels that
  // still sit on white.
  lp::AugmentOptions crop = opt;
  crop.crop_height = 32;
  crop.crop_width = 48;
  crop.crop_tip_p = 1.0;
  int cropped = 0;
  for (int k = 0; k < kDraws; ++k) {
    const lp::AugmentedSample a = lp::augment_sample(in.rgb, in.mask, 64, 96, crop, rng);
    ASSERT_EQ(a.image.size(), cv::Size(48, 32)) << "draw " << k;
    ASSERT_EQ(a.mask.size(), cv::Size(48, 32)) << "draw " << k;
    ASSERT_GT(cv::countNonZero(a.mask), 0) << "draw " << k << ": crop missed the tip";
    EXPECT_GT(grey_mean(a.image, a.mask), 0.85) << "draw " << k;
    ++cropped;
  }
  EXPECT_EQ(cropped, kDraws);

  // Same seed, same output.
  std::mt19937_64 r1(9), r2(9);
  lp::AugmentOptions full;
  const auto a1 = lp::augment_sample(in.rgb, in.mask, 64, 96, full, r1);
  const auto a2 = lp::augment_sample(in.rgb, in.mask, 64, 96, full, r2);
  EXPECT_EQ(cv::norm(a1.image, a2.image, cv::NORM_INF), 0.0);
  lp::AugmentOptions bad;
  bad.hflip_p = 2;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

namespace {
// A reddish "tissue" frame with a grey disc "instrument" in the mask.
struct TissueAndTool {
  cv::Mat rgb, mask;
  TissueAndTool() : rgb(128, 160, CV_8UC3, cv::Scalar(170, 90, 80)) {
    for (int y = 0; y < rgb.rows; ++y)
      for (int x = 0; x < rgb.cols; ++x) rgb.at<cv::Vec3b>(y, x)[1] = uchar(60 + (x + y) % 64);
    cv::circle(rgb, {70, 60}, 20, cv::Scalar(120, 120, 125), cv::FILLED);
    mask = disc_mask(128, 160, {70, 60}, 20, 1);
  }
};
// Identity geometry and no jitter: the output no longer depends on the draws of the base steps.
lp::AugmentOptions no_base_jitter() {
  lp::AugmentOptions o;
  o.hflip_p = o.vflip_p = 0;
  o.scale_min = o.scale_max = 1;
  o.rotate_deg = 0;
  o.brightness = o.contrast = o.hue_deg = 0;
  o.gamma_min = o.gamma_max = 1;
  o.blur_p = 0;
  o.noise_sigma_max = 0;
  return o;
}
cv::Scalar mean_rgb(const cv::Mat& img) {
  return cv::mean(img);
}
}  // namespace

// Each laparoscopic-video effect at probability 1 changes the image the way it names, keeps it in
// [0, 1] and keeps the mask (the field stop clears it outside its circle, nowhere else).
TEST(Augment, VideoEffectsChangeTheImageAsNamed) {
  const TissueAndTool in;
  const lp::AugmentOptions base = no_base_jitter();
  std::mt19937_64 r0(1);
  const lp::AugmentedSample plain = lp::augment_sample(in.rgb, in.mask, 64, 96, base, r0);
  const cv::Scalar m0 = mean_rgb(plain.image);
  using Set = std::function<void(lp::AugmentOptions&)>;
  using Check = std::function<void(const lp::AugmentedSample&, int)>;
  auto run = [&](const char* name, const Set& set, const Check& check) {
    lp::AugmentOptions o = base;
    set(o);
    o.validate();
    std::mt19937_64 rng(7);
    int checked = 0;
    for (int k = 0; k < 12; ++k) {
      const lp::AugmentedSample a = lp::augment_sample(in.rgb, in.mask, 64, 96, o, rng);
      double lo, hi;
      cv::minMaxLoc(a.image.reshape(1), &lo, &hi);
      EXPECT_GE(lo, 0.0) << name;
      EXPECT_LE(hi, 1.0) << name;
      check(a, k);
      ++checked;
    }
    EXPECT_EQ(checked, 12) << name;
  };
  auto same_mask = [&](const lp::AugmentedSample& a) {
    return cv::countNonZero(a.mask != plain.mask) == 0;
  };
  run(
      "channel_gain", [](auto& o) { o.channel_gain = 0.3; },
      [&](const auto& a, int k) {
        const cv::Scalar m = mean_rgb(a.image);
        // Gains move the channel ratios (the three gains are drawn independently).
        EXPECT_GT(std::abs(m[0] / m[1] - m0[0] / m0[1]) + std::abs(m[2] / m[1] - m0[2] / m0[1]),
                  1e-3)
            << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  run(
      "blood", [](auto& o) { o.blood_p = 1, o.blood_max = 0.5; },
      [&](const auto& a, int k) {
        const cv::Scalar m = mean_rgb(a.image);
        EXPECT_NEAR(m[0], m0[0], 1e-4) << k;  // red kept, green and blue scaled down
        EXPECT_LE(m[1], m0[1] + 1e-6) << k;
        EXPECT_LE(m[2], m0[2] + 1e-6) << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  run(
      "haze", [](auto& o) { o.haze_p = 1, o.haze_max = 0.6; },
      [&](const auto& a, int k) {  // towards white: every channel brightens
        const cv::Scalar m = mean_rgb(a.image);
        for (int c = 0; c < 3; ++c) EXPECT_GE(m[c], m0[c] - 1e-6) << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  run(
      "specular", [](auto& o) { o.specular_p = 1; },
      [&](const auto& a, int k) {  // a saturated spot where the frame had none
        double hi;
        cv::minMaxLoc(a.image.reshape(1), nullptr, &hi);
        EXPECT_GT(hi, 0.9) << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  run(
      "motion_blur", [](auto& o) { o.motion_blur_p = 1, o.motion_blur_max_px = 9; },
      [&](const auto& a, int k) {  // a normalised kernel: the mean stays, the image changes
        EXPECT_NEAR(mean_rgb(a.image)[1], m0[1], 0.01) << k;
        EXPECT_GT(cv::norm(a.image, plain.image, cv::NORM_L1) / a.image.total(), 1e-3) << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  run(
      "jpeg", [](auto& o) { o.jpeg_p = 1, o.jpeg_quality_min = 10; },
      [&](const auto& a, int k) {  // small, non-zero change
        const double d = cv::norm(a.image, plain.image, cv::NORM_L1) / (3.0 * a.image.total());
        EXPECT_GT(d, 1e-4) << k;
        EXPECT_LT(d, 0.08) << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  run(
      "recolour", [](auto& o) { o.recolour_p = 1; },
      [&](const auto& a, int k) {  // the instrument changes, the tissue 5 px away does not
        cv::Mat near;
        cv::dilate(plain.mask, near, cv::Mat(), cv::Point(-1, -1), 5);
        cv::Mat diff;
        cv::absdiff(a.image, plain.image, diff);
        std::vector<cv::Mat> ch;
        cv::split(diff, ch);
        cv::Mat d = cv::max(cv::max(ch[0], ch[1]), ch[2]);
        double far_max;
        cv::minMaxLoc(d, nullptr, &far_max, nullptr, nullptr, near == 0);
        EXPECT_LT(far_max, 1e-6) << k;
        EXPECT_GT(cv::norm(mean_rgb(a.image) - m0), 1e-4) << k;
        EXPECT_TRUE(same_mask(a)) << k;
      });
  int corners_stopped = 0;
  run(
      "field_stop", [](auto& o) { o.field_stop_p = 1; },
      [&](const auto& a, int k) {
        cv::Mat grey;
        cv::cvtColor(a.image, grey, cv::COLOR_RGB2GRAY);
        // Inside the circle nothing changes; outside it the frame is black and the mask empty.
        EXPECT_EQ(cv::countNonZero(a.mask & (plain.mask == 0)), 0) << k;
        EXPECT_EQ(cv::countNonZero(a.mask & (grey < 0.02)), 0) << k;
        corners_stopped += grey.at<float>(0, 0) < 0.02;
      });
  EXPECT_GT(corners_stopped, 0);  // radius <= 0.65 W: some circle leaves the corner out
  // An instrument everywhere: the stop clears the mask exactly where it blacks the frame out.
  {
    lp::AugmentOptions o = base;
    o.field_stop_p = 1;
    const cv::Mat all = cv::Mat::ones(in.mask.size(), CV_8UC1);
    std::mt19937_64 rng(3);
    int cleared = 0;
    for (int k = 0; k < 12; ++k) {
      const lp::AugmentedSample a = lp::augment_sample(in.rgb, all, 64, 96, o, rng);
      cv::Mat grey;
      cv::cvtColor(a.image, grey, cv::COLOR_RGB2GRAY);
      EXPECT_EQ(cv::countNonZero(a.mask & (grey < 0.02)), 0) << k;
      if (cv::countNonZero(a.mask == 0) == 0) continue;
      // Cleared pixels are the black outside (2 px in from the stop's feathered edge).
      cv::Mat deep;
      cv::erode(a.mask == 0, deep, cv::Mat(), cv::Point(-1, -1), 2, cv::BORDER_REPLICATE);
      if (cv::countNonZero(deep) > 0) {
        double hi;
        cv::minMaxLoc(grey, nullptr, &hi, nullptr, nullptr, deep);
        EXPECT_LT(hi, 0.02) << k;
      }
      ++cleared;
    }
    EXPECT_GT(cleared, 0);
  }
  lp::AugmentOptions bad = base;
  bad.jpeg_quality_min = 0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = base;
  bad.channel_gain = 1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = base;
  bad.paste_scale_min = 0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

// Copy-paste: the pasted instrument's pixels come from the source, the mask becomes the union,
// pixels away from it are untouched, and nothing lands on the destination's black field stop.
TEST(Augment, PasteInstrumentCompositesTheSourceAndUnitesTheMasks) {
  TissueAndTool dst;
  dst.rgb.colRange(0, 30).setTo(cv::Scalar(0, 0, 0));     // black vignette on the left
  cv::Mat src(64, 80, CV_8UC3, cv::Scalar(10, 200, 10));  // a green source, its bar white
  cv::Mat src_mask = cv::Mat::zeros(64, 80, CV_8UC1);
  cv::rectangle(src, {0, 28}, {79, 36}, cv::Scalar(250, 250, 250), cv::FILLED);
  cv::rectangle(src_mask, {0, 28}, {79, 36}, cv::Scalar(1), cv::FILLED);
  lp::AugmentOptions o;
  std::mt19937_64 rng(3);
  int pasted = 0;
  for (int k = 0; k < 20; ++k) {
    cv::Mat rgb = dst.rgb.clone(), mask = dst.mask.clone();
    lp::paste_instrument(rgb, mask, src, src_mask, o, rng);
    EXPECT_EQ(cv::countNonZero(dst.mask & (mask == 0)), 0) << k;  // a union
    const cv::Mat added = mask & (dst.mask == 0);
    // Nothing on the black vignette (2 px erosion margin).
    EXPECT_EQ(cv::countNonZero(added.colRange(0, 32)), 0) << k;
    if (cv::countNonZero(added) == 0) continue;
    ++pasted;
    // Pasted pixels are the (gain-jittered, feathered) white bar, not the green surround.
    cv::Mat inner;
    cv::erode(added, inner, cv::Mat(), cv::Point(-1, -1), 2);
    if (cv::countNonZero(inner) > 0) {
      const cv::Scalar m = cv::mean(rgb, inner);
      EXPECT_GT(m[0], 180) << k;
      EXPECT_GT(m[2], 180) << k;
    }
    // Pixels 5 px or more from both masks (the feathering kernel's reach) are the destination's:
    // a paste may also cover the disc, where the mask does not change.
    cv::Mat near;
    cv::dilate(mask, near, cv::Mat(), cv::Point(-1, -1), 5);
    cv::Mat diff;
    cv::absdiff(rgb, dst.rgb, diff);
    cv::cvtColor(diff, diff, cv::COLOR_RGB2GRAY);
    EXPECT_EQ(cv::countNonZero(diff & (near == 0)), 0) << k;
  }
  EXPECT_GT(pasted, 10);  // shifts of up to a quarter image keep most bars in view
  cv::Mat rgb = dst.rgb.clone(), grey_mask = dst.mask.clone();
  EXPECT_THROW(lp::paste_instrument(rgb, grey_mask, src, cv::Mat(src.size(), CV_32F), o, rng),
               std::invalid_argument);
}

TEST(ModelCard, Sha256KnownVectors) {
  EXPECT_EQ(lp::sha256_bytes(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(lp::sha256_bytes("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(lp::sha256_bytes("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(lp::sha256_bytes(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(ModelCard, WriteReadVerify) {
  TempDir d;
  const std::string model = (d.path() / "m.pt").string();
  std::ofstream(model) << "weights";
  lp::ModelCard c;
  c.kind = "segmentation";
  c.architecture = "unet11";
  c.input_height = 64;
  c.input_width = 96;
  c.extra_json = R"({"arch": {"width_mult": 0.125}})";
  lp::write_model_card(model, c);
  EXPECT_TRUE(fs::exists(d.path() / "m.json"));
  const lp::ModelCard r = lp::read_verified_card(model);
  EXPECT_EQ(r.input_width, 96);
  EXPECT_EQ(r.sha256, lp::sha256_bytes("weights"));
  EXPECT_EQ(lp::card_field(r, "arch/width_mult"), "0.125");
  // Bad model files are bad input (exit 2 in the tools), each named for what it is.
  auto error_of = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const lapfov::data::DataError& e) {
      return std::string(e.what());
    }
    return std::string("no DataError");
  };
  std::ofstream(model, std::ios::app) << "!";
  EXPECT_NE(error_of([&] { lp::read_verified_card(model); }).find(model + ": sha256 "),
            std::string::npos);
  fs::remove(d.path() / "m.json");
  EXPECT_NE(error_of([&] {
              lp::read_model_card(model);
            }).find((d.path() / "m.json").string() + ": model card missing"),
            std::string::npos);
  const std::string nope = (d.path() / "nope.pt").string();
  EXPECT_EQ(error_of([&] { lp::read_model_card(nope); }), nope + ": no such model file");
}

TEST(TipPoint, SnapMovesAnOutsideCentroidOntoTheMask) {
  // Open jaws: a V whose centroid lies between the arms, outside the mask.
  cv::Mat v = cv::Mat::zeros(60, 60, CV_8UC1);
  cv::line(v, {30, 50}, {10, 10}, cv::Scalar(255), 3);
  cv::line(v, {30, 50}, {50, 10}, cv::Scalar(255), 3);
  const auto c = lp::tip_point(v);
  ASSERT_TRUE(c.has_value());
  EXPECT_FALSE(lp::tip_inside(c->px, v));
  const auto s = lp::tip_point(v, lp::TipMode::kSnapToMask);
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(lp::tip_inside(s->px, v));
  EXPECT_LT(cv::norm(s->px - c->px), 12.0);  // the nearest arm pixel, not an arbitrary one
  // A centroid already inside is left alone.
  cv::Mat disc = disc_mask(40, 40, {20, 20}, 6);
  EXPECT_EQ(lp::tip_point(disc, lp::TipMode::kSnapToMask)->px, lp::tip_point(disc)->px);
}

TEST(TipRegion, OpenJawsCentroidLiesInTheRegionNotOnTheMask) {
  cv::Mat v = cv::Mat::zeros(60, 60, CV_8UC1);
  cv::line(v, {30, 50}, {10, 10}, cv::Scalar(255), 3);
  cv::line(v, {30, 50}, {50, 10}, cv::Scalar(255), 3);
  const cv::Mat region = lp::tip_region(v);
  ASSERT_EQ(region.size(), v.size());
  ASSERT_EQ(region.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(v & ~region), 0);                   // the mask is part of its region
  EXPECT_GT(cv::countNonZero(region), 2 * cv::countNonZero(v));  // plus the space between the jaws
  const auto c = lp::tip_point(v);
  ASSERT_TRUE(c.has_value());
  EXPECT_FALSE(lp::tip_inside(c->px, v));
  EXPECT_TRUE(lp::tip_inside(c->px, region));
  // A perfect segmentation of open jaws scores on the region, not on the bare pixels.
  const lp::SegImageMetrics self = lp::seg_image_metrics(v, v);
  EXPECT_TRUE(self.tip_hit);
  EXPECT_FALSE(self.tip_hit_on_mask);
  // A prediction on something else still misses, under both readings.
  const cv::Mat elsewhere = disc_mask(60, 60, {52, 52}, 4);
  const lp::SegImageMetrics away = lp::seg_image_metrics(elsewhere, v);
  EXPECT_FALSE(away.tip_hit);
  EXPECT_FALSE(away.tip_hit_on_mask);
  const lp::SegSummary s = lp::summarize({self, away});
  EXPECT_NEAR(s.itpa, 0.5, 1e-12);
  EXPECT_NEAR(s.itpa_on_mask, 0.0, 1e-12);
  // A convex blob is its own region; an empty mask has an empty region; wrong type is refused.
  const cv::Mat disc = disc_mask(40, 40, {20, 20}, 6);
  EXPECT_EQ(cv::countNonZero(lp::tip_region(disc) != (disc > 0)), 0);
  EXPECT_EQ(cv::countNonZero(lp::tip_region(cv::Mat::zeros(8, 8, CV_8UC1))), 0);
  EXPECT_THROW(lp::tip_region(cv::Mat::zeros(8, 8, CV_32FC1)), std::invalid_argument);
}
