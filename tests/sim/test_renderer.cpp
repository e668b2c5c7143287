#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdio>
#include <filesystem>

#include "common/scratch.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/sim/renderer.hpp"
#include "lapfov/sim/scenario.hpp"

using namespace lapfov;
using core::Mat4;
using core::Vec3;

namespace {

sim::RenderOptions exact_options() {
  sim::RenderOptions ro;
  ro.noise = false;
  return ro;
}

sim::Phantom flat_phantom(double extent = 0.6) {
  sim::PhantomOptions po;
  po.flat = true;
  po.extent_m = extent;
  po.grid = 31;
  po.texture_px = 256;
  return sim::make_phantom(po, 1);  // the plane z = 0 of base
}

}  // namespace

TEST(Renderer, PlaneDepthIsExact) {
  const sim::Phantom ph = flat_phantom();
  sim::Renderer r(exact_options());
  const auto& cam = r.options().camera;
  // Tilted views of the plane z = 0 from heights 4-16 cm.
  for (double h : {0.04, 0.08, 0.16}) {
    const Mat4 T_base_cam =
        core::make_transform(core::exp_so3(Vec3(M_PI + 0.35, 0.2, 0.4)), Vec3(0.01, -0.02, h));
    sim::RenderOutput out;
    r.render(ph, nullptr, T_base_cam, 1, out);
    const core::Mat3 R = T_base_cam.topLeftCorner<3, 3>();
    const Vec3 C = T_base_cam.topRightCorner<3, 1>();
    double max_err = 0;
    int n = 0;
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const Vec3 ray = R * Vec3((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        if (ray.z() >= 0) continue;
        const double z = -C.z() / ray.z();  // z-depth along a ray with unit cam-z component
        const Vec3 hit = C + z * ray;
        if (std::abs(hit.x()) > 0.29 || std::abs(hit.y()) > 0.29) continue;
        max_err = std::max(max_err, std::abs(out.depth.at<float>(v, u) - z));
        ++n;
      }
    EXPECT_GT(n, cam.width * cam.height / 2);
    std::printf("[plane depth] height %.2f m: %d px, max |depth - analytic| = %.3g m\n", h, n,
                max_err);
    EXPECT_LT(max_err, 1e-4) << "h = " << h;  // 0.1 mm
    EXPECT_LT(max_err, 1e-6) << "h = " << h;  // in fact float precision
  }
}

TEST(Renderer, ShaftDepthMatchesAnalyticCylinder) {
  const sim::Phantom ph = flat_phantom();
  sim::Renderer r(exact_options());
  const auto& cam = r.options().camera;
  const Mat4 T_base_cam = core::make_transform(core::exp_so3(Vec3(M_PI, 0, 0)), Vec3(0, 0, 0.2));
  sim::ToolState tool;
  tool.tip_base = Vec3(0.01, 0.005, 0.12);  // 8 cm in front of the camera
  tool.axis_base = Vec3(-0.8, 0.3, -0.5).normalized();
  tool.jaw_angle_rad = 0.5;
  sim::RenderOutput out;
  r.render(ph, &tool, T_base_cam, 1, out);
  // Independent closed form: infinite cylinder |(p - c) x a| = r along the camera ray.
  const Mat4 T_cam_base = core::inverse(T_base_cam);
  const Vec3 c = core::transform_point(T_cam_base, tool.tip_base);
  const Vec3 a = T_cam_base.topLeftCorner<3, 3>() * tool.axis_base;
  const double rad = tool.geometry.shaft_radius_m;
  int n = 0;
  double max_err = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      if (!out.tool_mask.at<uint8_t>(v, u) || out.tip_mask.at<uint8_t>(v, u)) continue;
      const Vec3 d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const Vec3 dxa = d.cross(a), cxa = (-c).cross(a);
      const double A = dxa.squaredNorm(), B = 2 * dxa.dot(cxa), C = cxa.squaredNorm() - rad * rad;
      const double disc = B * B - 4 * A * C;
      if (disc < 0) continue;  // the shaft's front ring (a disc) is not on the cylinder
      const double t = (-B - std::sqrt(disc)) / (2 * A);
      const double s = (t * d - c).dot(a);
      if (s > -tool.geometry.clevis_length_m - 1e-4) continue;  // skip the ring at the shaft end
      max_err = std::max(max_err, std::abs(out.depth.at<float>(v, u) - t));
      ++n;
    }
  EXPECT_GT(n, 200);
  std::printf("[shaft depth] %d px, max |depth - analytic cylinder| = %.3g m\n", n, max_err);
  EXPECT_LT(max_err, 1e-4);  // 0.1 mm
  // The tip is drawn: metal jaws in front of the shaft end.
  EXPECT_GT(cv::countNonZero(out.tip_mask), 30);
}

TEST(Renderer, ReprojectionWithLoggedPosesLandsWhereTheSurfaceIsDrawn) {
  // Protocol sequence, logged through the HDF5 writer and read back: what RoboDepth sees.
  sim::SequenceProtocol pr;
  pr.frames = 12;
  const sim::SequenceScene sc = sim::make_sequence_scene(sim::TissueStyle::kUterusPhantom, pr, 11);
  sim::Renderer r(exact_options());
  const auto& cam = r.options().camera;
  const std::string path = (lapfov::testing::process_temp_dir() / "lapfov_reproj.h5").string();
  {
    data::SequenceWriter w(path);
    data::SequenceMeta m = data::camera_sequence_meta("s", pr.frames, cam, pr.T_ee_cam);
    m.has_depth = true;
    w.begin_sequence(m);
    for (int i = 0; i < pr.frames; ++i) {
      sim::RenderOutput out;
      r.render(sc.phantom, &sc.tool, sc.T_base_cam[i], i, out);
      data::Frame f;
      f.image = out.image;
      f.depth = out.depth;
      f.T_base_ee = sc.T_base_ee_logged[i];
      w.append(f);
    }
  }
  data::SequenceFile file(path);
  const auto& meta = file.meta("s");
  const core::PinholeCamera K = core::PinholeCamera::from_K(meta.K, meta.width, meta.height);
  for (auto [n, m] : {std::pair{0, 1}, {0, 8}, {11, 3}}) {
    const data::Frame fn = file.read_frame("s", n);
    const Mat4 T_base_cam_n = fn.T_base_ee * meta.T_ee_cam;
    const Mat4 T_base_cam_m = file.poses("s")[m] * meta.T_ee_cam;
    const Mat4 T_m_n = core::inverse(T_base_cam_m) * T_base_cam_n;
    // Where the renderer draws each surface point in frame m: its surface-coordinate map.
    sim::RenderOutput om;
    r.render(sc.phantom, &sc.tool, sc.T_base_cam[m], 1, om, /*want_surface=*/true);
    std::vector<double> errs;
    for (int v = 8; v < cam.height - 8; v += 7)
      for (int u = 8; u < cam.width - 8; u += 7) {
        const float z = fn.depth.at<float>(v, u);
        if (z <= 0) continue;
        const Vec3 X_n = K.backproject({double(u), double(v)}, z);
        const Vec3 X_base = core::transform_point(T_base_cam_n, X_n);
        const Vec3 X_m = core::transform_point(T_m_n, X_n);
        const auto uv = K.project(X_m);
        if (!uv || !K.in_image(*uv, 3)) continue;
        const int iu = static_cast<int>(std::round(uv->x())),
                  iv = static_cast<int>(std::round(uv->y()));
        // Points hidden in frame m (by the tool or a tissue fold) are not drawn there at all.
        if (om.depth.at<float>(iv, iu) < X_m.z() - 0.001) continue;
        // Skip occlusion boundaries: need a smooth depth neighbourhood in frame m.
        const float z0 = om.depth.at<float>(iv, iu);
        bool smooth = z0 > 0;
        for (int dv = -1; dv <= 1 && smooth; ++dv)
          for (int du = -1; du <= 1 && smooth; ++du)
            smooth = std::abs(om.depth.at<float>(iv + dv, iu + du) - z0) < 0.002f &&
                     om.tool_mask.at<uint8_t>(iv + dv, iu + du) == om.tool_mask.at<uint8_t>(iv, iu);
        if (!smooth) continue;
        auto S = [&](int uu, int vv) {
          const cv::Vec3f s = om.surface_base.at<cv::Vec3f>(vv, uu);
          return Vec3(s[0], s[1], s[2]);
        };
        // Sub-pixel location of X in frame m from the local surface-coordinate Jacobian.
        Eigen::Matrix<double, 3, 2> J;
        J.col(0) = 0.5 * (S(iu + 1, iv) - S(iu - 1, iv));
        J.col(1) = 0.5 * (S(iu, iv + 1) - S(iu, iv - 1));
        const Eigen::Vector2d delta =
            (J.transpose() * J).ldlt().solve(J.transpose() * (X_base - S(iu, iv)));
        const Eigen::Vector2d drawn(iu + delta.x(), iv + delta.y());
        errs.push_back((drawn - *uv).norm());
      }
    ASSERT_GT(errs.size(), 200u) << n << "->" << m;
    std::sort(errs.begin(), errs.end());
    std::printf(
        "[reprojection] frame %d -> %d: %zu points, median %.4f px, p99 %.4f px, max %.4f px\n", n,
        m, errs.size(), errs[errs.size() / 2], errs[errs.size() * 99 / 100], errs.back());
    EXPECT_LT(errs[errs.size() / 2], 0.1) << n << "->" << m;
    EXPECT_LT(errs[errs.size() * 99 / 100], 0.5) << n << "->" << m;
  }
}

TEST(Renderer, DeterministicForASeed) {
  sim::SequenceProtocol pr;
  pr.frames = 3;
  const auto a = sim::make_sequence_scene(sim::TissueStyle::kTrainerPad, pr, 5);
  const auto b = sim::make_sequence_scene(sim::TissueStyle::kTrainerPad, pr, 5);
  sim::Renderer r1{sim::RenderOptions{}}, r2{sim::RenderOptions{}};
  sim::RenderOutput o1, o2;
  r1.render(a.phantom, &a.tool, a.T_base_cam[2], 99, o1);
  r2.render(b.phantom, &b.tool, b.T_base_cam[2], 99, o2);
  EXPECT_EQ(cv::norm(o1.image, o2.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(o1.depth, o2.depth, cv::NORM_INF), 0.0);
  const auto c = sim::make_sequence_scene(sim::TissueStyle::kTrainerPad, pr, 6);
  r2.render(c.phantom, &c.tool, c.T_base_cam[2], 99, o2);
  EXPECT_GT(cv::norm(o1.image, o2.image, cv::NORM_L1), 0.0);
}

TEST(Scenario, ProtocolStepsAreOneMillimetreAndKeepTheTipInView) {
  sim::SequenceProtocol pr;
  pr.frames = 120;
  sim::Renderer r(exact_options());
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto sc = sim::make_sequence_scene(sim::TissueStyle::kUterusPhantom, pr, seed);
    ASSERT_EQ(sc.T_base_cam.size(), 120u);
    for (size_t i = 1; i < sc.T_base_cam.size(); ++i) {
      const double step =
          (sc.T_base_cam[i].topRightCorner<3, 1>() - sc.T_base_cam[i - 1].topRightCorner<3, 1>())
              .norm();
      EXPECT_NEAR(step, 1e-3, 1e-4) << "seed " << seed << " frame " << i;
      // The scope pivots about its trocar: the trocar stays on the optical axis.
      const Vec3 p = core::transform_point(core::inverse(sc.T_base_cam[i]), sc.trocar_base);
      EXPECT_LT(p.head<2>().norm(), 1e-9);
      std::string why;
      EXPECT_TRUE(core::is_rigid(sc.T_base_ee_logged[i], 1e-9, &why)) << why;
    }
    for (int i : {0, 40, 80, 119}) {
      sim::RenderOutput out;
      r.render(sc.phantom, &sc.tool, sc.T_base_cam[i], 1, out);
      EXPECT_GT(cv::countNonZero(out.tip_mask), 20) << "seed " << seed << " frame " << i;
    }
  }
}
