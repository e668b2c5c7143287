// Test-time metric scale from the robot's motion: a depth map that is off by a factor is brought
// back by the photometric error of the logged relative pose (perception/motion_scale.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "lapfov/perception/motion_scale.hpp"
#include "test_depth_scene.hpp"

namespace lapfov::perception {
namespace {

using namespace testing;  // the shared scene (kW, kH, kF, kZ0) and its renderer

cv::Mat to_rgb8(const torch::Tensor& chw) {
  auto hwc = (chw.permute({1, 2, 0}).clamp(0, 1) * 255.0).round().to(torch::kUInt8).contiguous();
  return cv::Mat(kH, kW, CV_8UC3, hwc.data_ptr()).clone();
}

cv::Mat to_depth(const torch::Tensor& d) {
  auto c = d[0].contiguous();
  return cv::Mat(kH, kW, CV_32FC1, c.data_ptr<float>()).clone();
}

struct Scene {
  Eigen::Matrix3d K = test_K(kW, kH, kF);
  Eigen::Matrix4d T_tgt = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d T_src = camera_motion({0.006, -0.003, 0.004}, {0.3, 1.0, 0.2}, 0.02);
  cv::Mat rgb_tgt, rgb_src, depth_tgt;
  Eigen::Matrix4d T_src_tgt;
  Scene() {
    const auto n = render_plane(T_tgt, K, kW, kH, kZ0), m = render_plane(T_src, K, kW, kH, kZ0);
    rgb_tgt = to_rgb8(n.image);
    rgb_src = to_rgb8(m.image);
    depth_tgt = to_depth(n.depth);
    T_src_tgt = core::inverse(T_src) * T_tgt;
  }
  MotionScaleOptions options() const {
    MotionScaleOptions o;
    o.work_width = kW;
    o.work_height = kH;
    return o;
  }
};

TEST(MotionScale, RecoversTheFactorADepthMapIsOffBy) {
  Scene s;
  for (double wrong : {0.7, 1.0, 1.3}) {
    const auto e = estimate_motion_scale(s.depth_tgt * wrong, s.rgb_tgt, s.rgb_src, s.K,
                                         s.T_src_tgt, {}, s.options());
    ASSERT_TRUE(e.ok) << e.why;
    EXPECT_NEAR(e.scale * wrong, 1.0, 0.03) << "depth x " << wrong;
    EXPECT_LE(e.error_at_scale, e.error_at_one + 1e-9);
    EXPECT_GT(e.valid_fraction, 0.5);
  }
}

TEST(MotionScale, RefusesWhatCannotFixAScale) {
  Scene s;
  auto o = s.options();
  o.min_baseline_m = 0.05;  // the scene's 7.8 mm baseline is below it
  auto e = estimate_motion_scale(s.depth_tgt, s.rgb_tgt, s.rgb_src, s.K, s.T_src_tgt, {}, o);
  EXPECT_FALSE(e.ok);
  EXPECT_EQ(e.scale, 1.0);
  EXPECT_NE(e.why.find("baseline"), std::string::npos);
  // A factor outside the search range ends at its edge and is refused, not clipped.
  e = estimate_motion_scale(s.depth_tgt * 3.0, s.rgb_tgt, s.rgb_src, s.K, s.T_src_tgt, {},
                            s.options());
  EXPECT_FALSE(e.ok);
  EXPECT_NE(e.why.find("edge"), std::string::npos);
}

TEST(MotionScale, BadInputGetsAClearError) {
  Scene s;
  cv::Mat nan_depth = s.depth_tgt.clone();
  nan_depth.at<float>(3, 3) = std::nanf("");
  EXPECT_THROW(estimate_motion_scale(nan_depth, s.rgb_tgt, s.rgb_src, s.K, s.T_src_tgt),
               std::invalid_argument);
  Eigen::Matrix4d bad = s.T_src_tgt;
  bad(0, 3) = std::nan("");
  EXPECT_THROW(estimate_motion_scale(s.depth_tgt, s.rgb_tgt, s.rgb_src, s.K, bad),
               std::invalid_argument);
  EXPECT_THROW(estimate_motion_scale(s.depth_tgt, s.rgb_tgt, cv::Mat(), s.K, s.T_src_tgt),
               std::invalid_argument);
  EXPECT_THROW(estimate_motion_scale(cv::Mat(), s.rgb_tgt, s.rgb_src, s.K, s.T_src_tgt),
               std::invalid_argument);
  MotionScaleOptions o;
  o.max_scale = o.min_scale;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(MotionScale, TrackerKeepsTheMedianOfAcceptedEstimates) {
  MotionScaleTracker t(3);
  EXPECT_EQ(t.scale(), 1.0);
  auto est = [](double s, bool ok = true) {
    MotionScaleEstimate e;
    e.ok = ok;
    e.scale = s;
    return e;
  };
  t.add(est(1.2));
  t.add(est(5.0, false));  // rejected: ignored
  EXPECT_NEAR(t.scale(), 1.2, 1e-12);
  t.add(est(0.8));
  EXPECT_NEAR(t.scale(), std::sqrt(1.2 * 0.8), 1e-12);  // even count: geometric mid
  t.add(est(1.5));
  EXPECT_NEAR(t.scale(), 1.2, 1e-12);
  t.add(est(2.0));  // window 3 drops 1.2: {0.8, 1.5, 2.0}
  EXPECT_NEAR(t.scale(), 1.5, 1e-12);
  EXPECT_EQ(t.count(), 3);
  t.reset();
  EXPECT_EQ(t.scale(), 1.0);
}

}  // namespace
}  // namespace lapfov::perception
