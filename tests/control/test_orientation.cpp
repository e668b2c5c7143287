#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lapfov/core/linalg.hpp"
#include "servo_fixture.hpp"

using namespace lapfov::control;
using namespace lapfov::control::testing;
namespace core = lapfov::core;

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
Mat4 roll(const Mat4& T, double a) {
  return T * core::make_transform(core::exp_so3(Vec3(0, 0, a)), Vec3::Zero());
}
// Pitch/yaw the camera about the trocar (a pure RCM motion).
Mat4 pivot(const Scene& s, const Mat4& T_base_cam, const Vec3& w_base) {
  const Mat3 R = core::exp_so3(w_base);
  const Vec3 t = s.model.p_base_trocar;
  Mat4 T = T_base_cam;
  T.topLeftCorner<3, 3>() = R * T_base_cam.topLeftCorner<3, 3>();
  T.topRightCorner<3, 1>() = t + R * (T_base_cam.topRightCorner<3, 1>() - t);
  return T;
}
}  // namespace

TEST(Orientation, FitAffineRecoversAKnownMap) {
  Eigen::Matrix2d A;
  A << 1.2, -0.3, 0.4, 0.9;
  const Vec2 t(0.05, -0.02);
  std::array<Vec2, 6> p{Vec2(0, 0),      Vec2(0.1, 0),   Vec2(0, 0.2),
                        Vec2(-0.3, 0.1), Vec2(0.2, 0.2), Vec2(-0.1, -0.2)};
  std::array<Vec2, 6> q;
  for (int i = 0; i < 6; ++i) q[i] = A * p[i] + t;
  const AffineFit f = fit_affine(p.data(), q.data(), 6);
  ASSERT_TRUE(f.ok);
  EXPECT_LT((f.A - A).norm(), 1e-12);
  EXPECT_LT((f.t - t).norm(), 1e-12);
  EXPECT_FALSE(fit_affine(p.data(), q.data(), 2).ok);
}

TEST(Orientation, PolarAngleOfARolledMapShiftsByTheRoll) {
  // The closed form behind MRC: polar(A R(theta)).phi = polar(A).phi + theta.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    Eigen::Matrix2d A;
    A << 1.0 + 0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng), 1.0 + 0.3 * u(rng);
    const double th = 1.2 * u(rng);
    const Eigen::Matrix2d R = core::exp_so3(Vec3(0, 0, th)).topLeftCorner<2, 2>();
    const double d = misorientation_rad(A * R) - misorientation_rad(A) - th;
    EXPECT_LT(std::abs(std::remainder(d, 2 * 3.14159265358979323846)), 1e-12);
  }
}

TEST(Orientation, MrcRecoversAKnownScopeRollWithinHalfADegree) {
  Scene s = make_scene();
  double worst = 0.0;
  for (double a_deg = -60.0; a_deg <= 60.0; a_deg += 7.5) {
    const Mat4 T = roll(s.T_base_cam0, a_deg * kDeg);
    const AffineFit fit = affine_between_views(T, s.model.T_base_nls, s.ref);
    ASSERT_TRUE(fit.ok);
    worst = std::max(worst, std::abs(mrc_theta(fit.A) + a_deg * kDeg));
  }
  RecordProperty("worst_error_deg", ::testing::PrintToString(worst / kDeg));
  EXPECT_LT(worst / kDeg, 0.5);
  EXPECT_LT(worst, 1e-9);  // exact without noise
}

TEST(Orientation, MrcRecoversTheRollAfterAPivotAndWithPixelNoise) {
  // After an RCM pivot the view is also sheared: theta* of the pivoted view, rolled by a, is
  // theta*(pivoted) - a. With 0.5 px noise on the reference points the error stays < 0.5 deg.
  Scene s = make_scene();
  std::mt19937 rng(13);
  std::normal_distribution<double> noise(0.0, 0.5 / s.model.camera.fx);
  const Mat4 P = pivot(s, s.T_base_cam0, Vec3(0.15, -0.2, 0.05));
  const double th0 = mrc_theta(affine_between_views(P, s.model.T_base_nls, s.ref).A);
  double worst_deg = 0.0;
  for (double a_deg : {-40.0, -15.0, 5.0, 25.0, 45.0}) {
    const Mat4 T = roll(P, a_deg * kDeg);
    std::array<Vec2, ReferencePoints::kCapacity> p, q;
    for (int i = 0; i < s.ref.count; ++i) {
      const Vec3 a = core::transform_point(core::inverse(T), s.ref.p_base[i]);
      const Vec3 b = core::transform_point(core::inverse(s.model.T_base_nls), s.ref.p_base[i]);
      p[i] = a.head<2>() / a.z() + Vec2(noise(rng), noise(rng));
      q[i] = b.head<2>() / b.z() + Vec2(noise(rng), noise(rng));
    }
    const AffineFit fit = fit_affine(p.data(), q.data(), s.ref.count);
    worst_deg = std::max(worst_deg, std::abs(mrc_theta(fit.A) - (th0 - a_deg * kDeg)) / kDeg);
  }
  RecordProperty("worst_error_deg", ::testing::PrintToString(worst_deg));
  EXPECT_LT(worst_deg, 0.5);
}

TEST(Orientation, IvpPutsTheCameraXAxisIntoTheHorizontalPlane) {
  Scene s = make_scene();
  const Vec3 n = s.model.T_base_nls.block<3, 1>(0, 1);
  EXPECT_NEAR(ivp_theta(s.T_base_cam0.topLeftCorner<3, 3>(), n), 0.0, 1e-12);
  const Mat4 P = roll(pivot(s, s.T_base_cam0, Vec3(0.2, 0.3, -0.1)), 0.4);
  const double th = ivp_theta(P.topLeftCorner<3, 3>(), n);
  const Mat4 C = roll(P, th);
  EXPECT_NEAR((C.block<3, 1>(0, 0).dot(n)), 0.0, 1e-12);
  EXPECT_GT((C.block<3, 1>(0, 1).dot(n)), 0.0);
}

TEST(Orientation, MisorientationIsZeroAtTheNaturalLineOfSight) {
  Scene s = make_scene();
  const AffineFit fit = affine_between_views(s.T_base_cam0, s.model.T_base_nls, s.ref);
  ASSERT_TRUE(fit.ok);
  EXPECT_LT((fit.A - Eigen::Matrix2d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(misorientation_rad(fit.A), 0.0, 1e-12);
}
