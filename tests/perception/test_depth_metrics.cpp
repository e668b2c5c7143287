// Table II metrics, the cylinder baseline on a rendered shaft, and RoboDepth's input checks.
#include <unistd.h>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <hdf5.h>
#include <nlohmann/json.hpp>

#include "common/scratch.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/cylinder.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/robodepth_train.hpp"
#include "test_depth_scene.hpp"

namespace lapfov::perception {
namespace {

namespace fs = std::filesystem;

TEST(DepthMetrics, MedianInMaskIgnoresUnknownDepth) {
  cv::Mat d = (cv::Mat_<float>(2, 3) << 0.1f, 0.2f, 0.0f, 0.4f, NAN, 0.3f);
  cv::Mat m = (cv::Mat_<uint8_t>(2, 3) << 1, 1, 1, 1, 1, 0);
  EXPECT_NEAR(median_in_mask(d, m), 0.2, 1e-7);  // {0.1, 0.2, 0.4}
  m.at<uint8_t>(1, 2) = 1;                       // {0.1, 0.2, 0.3, 0.4}
  EXPECT_NEAR(median_in_mask(d, m), 0.25, 1e-7);
  EXPECT_TRUE(std::isnan(median_in_mask(d, cv::Mat::zeros(2, 3, CV_8UC1))));
}

TEST(DepthMetrics, BinsByGroundTruthWithHandValues) {
  // Two samples in bin 1, one in bin 3, none in bin 2, one outside.
  std::vector<TipDepthSample> s{{0.05, 0.055}, {0.07, 0.063}, {0.15, 0.12}, {0.30, 0.31}};
  const auto rep = tip_depth_report(s, default_depth_bin_edges());
  ASSERT_EQ(rep.bins.size(), 3u);
  EXPECT_EQ(rep.bins[0].count, 2);
  EXPECT_NEAR(rep.bins[0].abs_rel_mean, 0.1, 1e-9);  // 0.1 and 0.1
  EXPECT_NEAR(rep.bins[0].abs_rel_std, 0.0, 1e-9);
  EXPECT_NEAR(rep.bins[0].rmse_m, std::sqrt((0.005 * 0.005 + 0.007 * 0.007) / 2), 1e-12);
  EXPECT_TRUE(rep.bins[1].empty());
  EXPECT_EQ(rep.bins[2].count, 1);
  EXPECT_NEAR(rep.bins[2].abs_rel_mean, 0.2, 1e-9);
  EXPECT_EQ(rep.overall.count, 3);
  EXPECT_NEAR(rep.overall.abs_rel_mean, (0.1 + 0.1 + 0.2) / 3, 1e-9);
  EXPECT_EQ(rep.num_outside, 1);
  // The last bin is closed at 0.16 m.
  EXPECT_EQ(tip_depth_report({{0.16, 0.16}}, default_depth_bin_edges()).bins[2].count, 1);
}

TEST(DepthMetrics, EmptyBinsAreReportedAsEmptyNotNaN) {
  DepthMethodResult r;
  r.method = "RoboDepth";
  r.tip = tip_depth_report({{0.05, 0.05}}, default_depth_bin_edges());
  const std::string js = depth_results_to_json({r});
  EXPECT_EQ(js.find("NaN"), std::string::npos);
  EXPECT_EQ(js.find("nan"), std::string::npos);
  const auto j = nlohmann::json::parse(js);
  const auto& b2 = j["methods"][0]["tip_depth"]["bins"][1];
  EXPECT_TRUE(b2["empty"].get<bool>());
  EXPECT_TRUE(b2["abs_rel_mean"].is_null());
  const std::string md = depth_results_to_markdown({r});
  EXPECT_NE(md.find("empty"), std::string::npos);
  EXPECT_EQ(md.find("nan"), std::string::npos);
}

TEST(DepthMetrics, DenseAbsRelRmseDelta) {
  cv::Mat gt(1, 4, CV_32FC1, cv::Scalar(0.1f));
  cv::Mat pred = (cv::Mat_<float>(1, 4) << 0.1f, 0.11f, 0.13f, 0.0f);  // last: no prediction
  DenseDepthAccumulator acc(0.01, 1.0);
  acc.add(pred, gt);
  const auto m = acc.result();
  EXPECT_EQ(m.frames, 1);
  EXPECT_NEAR(m.abs_rel, (0.0 + 0.1 + 0.3) / 3, 1e-6);
  EXPECT_NEAR(m.rmse_m, std::sqrt((0.0001 + 0.0009) / 3), 1e-6);
  EXPECT_NEAR(m.delta_1_25, 2.0 / 3.0, 1e-9);
}

// ---- Cylinder baseline on an exactly rendered shaft -------------------------------------

struct RenderedTool {
  cv::Mat tool, tip, depth;
  Eigen::Matrix3d K;
};

RenderedTool render_shaft(const Eigen::Vector3d& entry, const Eigen::Vector3d& tip_end,
                          double radius) {
  RenderedTool r;
  const int W = 320, H = 256;
  r.K = testing::test_K(W, H, 250.0);
  r.tool = cv::Mat::zeros(H, W, CV_8UC1);
  r.tip = cv::Mat::zeros(H, W, CV_8UC1);
  r.depth = cv::Mat::zeros(H, W, CV_32FC1);
  const Eigen::Vector3d d = (tip_end - entry).normalized();
  const double L = (tip_end - entry).norm();
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const double z = ray_cylinder_depth({double(u), double(v)}, r.K, d, entry, radius);
      const Eigen::Vector3d X = z * (r.K.inverse() * Eigen::Vector3d(u, v, 1));
      const double dist = ((X - entry).cross(d)).norm();
      const double a = (X - entry).dot(d);
      if (std::abs(dist - radius) > 1e-6 || a < 0 || a > L) continue;
      r.tool.at<uint8_t>(v, u) = 255;
      r.depth.at<float>(v, u) = static_cast<float>(z);
      if (a > L - 0.006) r.tip.at<uint8_t>(v, u) = 255;
    }
  return r;
}

TEST(DepthCylinder, AxisFromExactContourLines) {
  // Synthetic check of the geometry core: tangent planes of a known cylinder.
  const Eigen::Matrix3d K = testing::test_K(320, 256, 250.0);
  const Eigen::Vector3d P(0.01, -0.005, 0.09), d = Eigen::Vector3d(1, 0.3, 0.4).normalized();
  const double r = 0.0025;
  // Image lines through the projections of the two silhouette generators.
  const Eigen::Vector3d P0 = P - P.dot(d) * d;  // foot of the perpendicular
  const Eigen::Vector3d e = P0.normalized(), side = d.cross(e).normalized();
  const double s = std::sqrt(P0.squaredNorm() - r * r);
  cv::Vec3d lines[2];
  for (int k = 0; k < 2; ++k) {
    const double sg = k ? 1.0 : -1.0;
    // Tangent plane normal: unit n with n.d = 0 and n.P0 = r.
    const Eigen::Vector3d n = (r / P0.norm()) * e + sg * (s / P0.norm()) * side;
    const Eigen::Vector3d l = K.transpose().inverse() * n;
    lines[k] = cv::Vec3d(l.x(), l.y(), l.z());
  }
  Eigen::Vector3d pu = K * P0;
  Eigen::Vector3d dir, foot;
  ASSERT_TRUE(cylinder_from_contour_lines(lines[0], lines[1], {pu.x() / pu.z(), pu.y() / pu.z()}, K,
                                          r, &dir, &foot));
  EXPECT_LT(std::min((dir - d).norm(), (dir + d).norm()), 1e-9);
  EXPECT_LT((foot - P0).norm(), 1e-9);
}

TEST(DepthCylinder, TipDepthOfRenderedShaft) {
  for (double z_tip : {0.06, 0.10, 0.14}) {
    const Eigen::Vector3d tip(0.004, 0.006, z_tip), entry(-0.09, -0.05, z_tip - 0.04);
    const auto rt = render_shaft(entry, tip, 0.0025);
    const double gt = median_in_mask(rt.depth, rt.tip);
    const auto fit = estimate_tool_cylinder(rt.tool, rt.tip, rt.K);
    ASSERT_TRUE(fit.ok) << fit.why;
    EXPECT_NEAR(fit.tip_depth_m / gt, 1.0, 0.05)
        << "z_tip " << z_tip << " gt " << gt << " est " << fit.tip_depth_m;
  }
}

TEST(DepthCylinder, ReportsFailureInsteadOfThrowing) {
  cv::Mat empty = cv::Mat::zeros(64, 64, CV_8UC1);
  const auto fit = estimate_tool_cylinder(empty, empty, testing::test_K(64, 64, 50));
  EXPECT_FALSE(fit.ok);
  EXPECT_FALSE(fit.why.empty());
  EXPECT_THROW(
      estimate_tool_cylinder(empty, cv::Mat::zeros(32, 32, CV_8UC1), testing::test_K(64, 64, 50)),
      std::invalid_argument);
}

// ---- Input checks of RoboDepth training -------------------------------------------------

std::vector<Eigen::Matrix4d> line_poses(int n, double step_m) {
  std::vector<Eigen::Matrix4d> T(n, Eigen::Matrix4d::Identity());
  for (int i = 0; i < n; ++i)
    T[i].topRightCorner<3, 1>() = Eigen::Vector3d(0.4 + i * step_m, 0.1, 0.3);
  return T;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const data::DataError& e) {
    return e.what();
  }
  return "(no DataError)";
}

TEST(DepthTrainInput, ClearErrorsForUnusableSequences) {
  RoboDepthTrainOptions o;
  const Eigen::Matrix4d X = Eigen::Matrix4d::Identity();
  EXPECT_NE(message_of([&] {
              validate_training_sequence("f.h5: /sequences/a", line_poses(1, 0.001), X, o);
            }).find("at least 2"),
            std::string::npos);
  const std::string same = message_of(
      [&] { validate_training_sequence("f.h5: /sequences/b", line_poses(5, 0.0), X, o); });
  EXPECT_NE(same.find("no baseline"), std::string::npos) << same;
  EXPECT_NE(same.find("/sequences/b"), std::string::npos);
  auto mm = line_poses(5, 1.0);
  for (auto& T : mm) T.topRightCorner<3, 1>() *= 1000.0;
  EXPECT_NE(message_of([&] {
              validate_training_sequence("f.h5: /sequences/c", mm, X, o);
            }).find("millimetres"),
            std::string::npos);
  EXPECT_EQ(message_of([&] { validate_training_sequence("ok", line_poses(5, 0.001), X, o); }),
            "(no DataError)");
}

TEST(DepthTrainInput, MissingHandEyeCalibrationIsNamed) {
  const fs::path p = lapfov::testing::process_temp_dir() / "lapfov_test_no_ee_cam.h5";
  {
    data::SequenceWriter w(p.string());
    data::SequenceMeta m;
    m.name = "s0";
    m.num_frames = 2;
    m.height = 8;
    m.width = 8;
    w.begin_sequence(m);
    for (int i = 0; i < 2; ++i) {
      data::Frame f;
      f.image = cv::Mat::zeros(8, 8, CV_8UC3);
      f.T_base_ee = line_poses(2, 0.001)[i];
      f.timestamp_s = i;
      w.append(f);
    }
    w.end_sequence();
    w.close();
  }
  const hid_t fid = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(fid, 0);
  ASSERT_GE(H5Ldelete(fid, "/sequences/s0/T_ee_cam", H5P_DEFAULT), 0);
  H5Fclose(fid);
  const std::string msg = message_of([&] { data::SequenceFile f(p.string()); });
  EXPECT_NE(msg.find("T_ee_cam"), std::string::npos) << msg;
  fs::remove(p);
}

}  // namespace
}  // namespace lapfov::perception
