#include <gtest/gtest.h>

#include <random>

#include "lapfov/control/ur5.hpp"

using namespace lapfov::control;
namespace core = lapfov::core;

namespace {
Vec6 random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  Vec6 q;
  for (int i = 0; i < 6; ++i) q(i) = u(rng);
  return q;
}

// Central finite differences of the flange pose: linear velocity and the rotation vector of
// R(q + h e_i) R(q - h e_i)^T / 2h.
Mat6 numeric_jacobian(const Ur5Model& m, const Vec6& q, double h) {
  Mat6 J;
  for (int i = 0; i < 6; ++i) {
    Vec6 qp = q, qm = q;
    qp(i) += h;
    qm(i) -= h;
    const Mat4 Tp = ur5_forward(m, qp), Tm = ur5_forward(m, qm);
    J.block<3, 1>(0, i) = (Tp.topRightCorner<3, 1>() - Tm.topRightCorner<3, 1>()) / (2 * h);
    J.block<3, 1>(3, i) =
        core::log_so3(Tp.topLeftCorner<3, 3>() * Tm.topLeftCorner<3, 3>().transpose()) / (2 * h);
  }
  return J;
}
}  // namespace

TEST(Ur5, ZeroPoseMatchesPublishedGeometry) {
  // All joints at zero: the arm lies stretched along -x of base (UR5 DH, standard convention).
  const Ur5Model m;
  const Mat4 T = ur5_forward(m, Vec6::Zero());
  EXPECT_NEAR(T(0, 3), -0.425 - 0.39225, 1e-12);
  EXPECT_NEAR(T(1, 3), -(0.10915 + 0.0823), 1e-12);
  EXPECT_NEAR(T(2, 3), 0.089159 - 0.09465, 1e-12);
  std::string why;
  EXPECT_TRUE(core::is_rigid(T, 1e-12, &why)) << why;
}

TEST(Ur5, JacobianMatchesFiniteDifferences) {
  const Ur5Model m;
  std::mt19937 rng(7);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Vec6 q = random_q(rng);
    const Mat6 J = ur5_jacobian(m, q);
    const Mat6 Jn = numeric_jacobian(m, q, 1e-6);
    const double rel = (J - Jn).norm() / J.norm();
    worst = std::max(worst, rel);
  }
  RecordProperty("worst_relative_error", ::testing::PrintToString(worst));
  EXPECT_LT(worst, 1e-5);
}

TEST(Ur5, DlsIsTheInverseAwayFromSingularitiesAndBoundedAtThem) {
  const Ur5Model m;
  const Vec6 q(0.3, -1.2, 1.5, -1.8, -1.57, 0.4);
  const Mat6 J = ur5_jacobian(m, q);
  double smin = 0;
  const Mat6 Ji = dls_inverse(J, m.dls, &smin);
  ASSERT_GT(smin, m.dls.sigma_threshold);
  EXPECT_LT((Ji * J - Mat6::Identity()).norm(), 1e-9);
  // Wrist singularity: q5 = 0 aligns joints 4 and 6.
  Vec6 qs = q;
  qs(4) = 0.0;
  const Mat6 Js = ur5_jacobian(m, qs);
  const Mat6 Jsi = dls_inverse(Js, m.dls, &smin);
  EXPECT_LT(smin, 1e-6);  // sigma from sqrt(eig(J J^T)): ~sqrt(eps) resolution
  EXPECT_TRUE(Jsi.allFinite());
  // |qd| <= |twist| / (2 lambda_max) for the damped inverse.
  EXPECT_LE(Jsi.norm(), 6.0 / (2.0 * m.dls.lambda_max) + 1e-9);
}

TEST(Ur5, NumericInverseKinematicsRoundTrip) {
  const Ur5Model m;
  const Vec6 q_true(0.2, -1.3, 1.6, -1.9, -1.5, 0.3);
  const Mat4 T = ur5_forward(m, q_true);
  Vec6 seed = q_true + Vec6::Constant(0.15);
  const IkResult r = ur5_inverse_numeric(m, T, seed);
  ASSERT_TRUE(r.converged) << r.position_error_m;
  EXPECT_LT((ur5_forward(m, r.q_rad) - T).norm(), 1e-8);
}

TEST(Ur5, LimitsValidateAndCheck) {
  JointLimits l;
  EXPECT_NO_THROW(l.validate());
  EXPECT_TRUE(within_position_limits(l, Vec6::Zero()));
  Vec6 q = Vec6::Zero();
  q(2) = 7.0;
  EXPECT_FALSE(within_position_limits(l, q));
  l.qd_max_radps(3) = 0.0;
  EXPECT_THROW(l.validate(), std::invalid_argument);
}
