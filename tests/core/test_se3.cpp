#include <gtest/gtest.h>

#include <random>

#include "lapfov/core/camera.hpp"
#include "lapfov/core/linalg.hpp"
#include "lapfov/core/rcm.hpp"
#include "lapfov/core/se3.hpp"

using namespace lapfov::core;

namespace {
Mat4 random_pose(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec6 xi;
  for (int i = 0; i < 6; ++i) xi(i) = n(rng);
  return exp_se3(xi);
}
}  // namespace

TEST(Se3, ExpLogRoundTrip) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Mat4 T = random_pose(rng);
    EXPECT_TRUE(is_rigid(T, 1e-9));
    EXPECT_LT((exp_se3(log_se3(T)) - T).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Se3, InverseAndCompose) {
  std::mt19937 rng(2);
  const Mat4 A = random_pose(rng), B = random_pose(rng);
  EXPECT_LT((compose(A, inverse(A)) - Mat4::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((inverse(compose(A, B)) - compose(inverse(B), inverse(A))).cwiseAbs().maxCoeff(),
            1e-12);
}

TEST(Se3, SkewIsCrossProduct) {
  const Vec3 a(0.3, -1.2, 2.0), b(-0.7, 0.4, 1.1);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-15);
}

TEST(Se3, InterpolateEndpointsAndMidpoint) {
  std::mt19937 rng(3);
  const Mat4 A = random_pose(rng), B = random_pose(rng);
  EXPECT_LT((interpolate(A, B, 0.0) - A).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((interpolate(A, B, 1.0) - B).cwiseAbs().maxCoeff(), 1e-9);
  const Mat4 M = interpolate(A, B, 0.5);
  // The midpoint is equidistant (in rotation angle) from both ends.
  EXPECT_NEAR(rotation_angle(A.topLeftCorner<3, 3>().transpose() * M.topLeftCorner<3, 3>()),
              rotation_angle(M.topLeftCorner<3, 3>().transpose() * B.topLeftCorner<3, 3>()), 1e-9);
}

TEST(Se3, RigidityCheckNamesTheProblem) {
  std::string why;
  Mat4 T = Mat4::Identity();
  T(0, 0) = 1.1;
  EXPECT_FALSE(is_rigid(T, 1e-6, &why));
  EXPECT_NE(why.find("orthonormal"), std::string::npos);
  T = Mat4::Identity();
  T(0, 0) = -1.0;
  EXPECT_FALSE(is_rigid(T, 1e-6, &why));
  EXPECT_NE(why.find("reflection"), std::string::npos);
  T = Mat4::Identity();
  T(1, 3) = std::nan("");
  EXPECT_FALSE(is_rigid(T, 1e-6, &why));
  EXPECT_NE(why.find("non-finite"), std::string::npos);
  T = Mat4::Identity();
  T(3, 0) = 0.5;
  EXPECT_FALSE(is_rigid(T, 1e-6, &why));
}

TEST(Camera, ProjectBackprojectRoundTrip) {
  PinholeCamera cam = PinholeCamera::from_hfov(320, 256, 70.0 * M_PI / 180.0);
  cam.dist = {-0.2, 0.05, 0.001, -0.0005, 0.0};
  for (double u = 5; u < 320; u += 37)
    for (double v = 5; v < 256; v += 29) {
      const Eigen::Vector3d p = cam.backproject({u, v}, 0.073);
      EXPECT_NEAR(p.z(), 0.073, 1e-15);
      const auto uv = cam.project(p);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), u, 1e-6);
      EXPECT_NEAR(uv->y(), v, 1e-6);
    }
  EXPECT_FALSE(cam.project({0.0, 0.0, -1.0}).has_value());
}

TEST(Camera, HfovGivesExpectedFocal) {
  const PinholeCamera cam = PinholeCamera::from_hfov(320, 256, M_PI / 2);
  EXPECT_NEAR(cam.fx, 160.0, 1e-12);
  // A point on the edge of the horizontal FOV lands on the image border.
  const auto uv = cam.project({1.0, 0.0, 1.0});
  EXPECT_NEAR(uv->x(), cam.cx + 160.0, 1e-12);
}

TEST(Linalg, PinvIdentities) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n;
  Eigen::Matrix<double, 2, 4> A;
  for (int i = 0; i < 8; ++i) A(i / 4, i % 4) = n(rng);
  const Eigen::Matrix<double, 4, 2> P = damped_pinv_wide(A);
  EXPECT_LT((A * P - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((P - pinv_svd(A)).cwiseAbs().maxCoeff(), 1e-10);
  // Penrose conditions for a tall matrix.
  Eigen::Matrix<double, 6, 4> B;
  for (int i = 0; i < 24; ++i) B(i / 4, i % 4) = n(rng);
  const Eigen::Matrix<double, 4, 6> Bp = damped_pinv_tall(B);
  EXPECT_LT((B * Bp * B - B).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((Bp * B * Bp - Bp).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((Bp - pinv_svd(B)).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Linalg, PolarRecoversRotation) {
  for (double phi : {-2.5, -0.3, 0.0, 0.01, 1.2, 3.0}) {
    Eigen::Matrix2d R;
    R << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
    Eigen::Matrix2d S;
    S << 1.3, 0.2, 0.2, 0.7;  // symmetric positive definite
    const Polar2 p = polar_decomposition(R * S);
    EXPECT_NEAR(p.phi, phi, 1e-12);
    EXPECT_LT((p.S - S).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((p.R * p.S - R * S).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Linalg, PolarMatchesSvdForm) {
  // The paper's form: A = U D V^T, R = U V^T.
  Eigen::Matrix2d A;
  A << 0.9, -0.4, 0.5, 1.1;
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix2d R = svd.matrixU() * svd.matrixV().transpose();
  EXPECT_NEAR(polar_decomposition(A).phi, std::atan2(R(1, 0), R(0, 0)), 1e-12);
}

TEST(Rcm, ErrorIsZeroOnAxisAndMeasuresOffset) {
  const Vec3 trocar(0.4, 0.1, 0.3);
  const Mat4 T = camera_through_trocar(trocar, Vec3(0.1, 0.2, -1.0), 0.05, Vec3::UnitX());
  RcmState s = rcm_state(T, trocar);
  EXPECT_LT(s.error_m.norm(), 1e-12);
  EXPECT_NEAR(s.insertion_m, -0.05, 1e-12);
  EXPECT_LT((s.T_base_rcm.topRightCorner<3, 1>() - trocar).norm(), 1e-12);
  Mat4 T2 = T;
  T2.topRightCorner<3, 1>() += 0.002 * T.block<3, 1>(0, 0);  // slide along cam x by 2 mm
  s = rcm_state(T2, trocar);
  EXPECT_NEAR(s.error_m.x(), -0.002, 1e-12);
  EXPECT_NEAR(s.error_m.y(), 0.0, 1e-12);
}
