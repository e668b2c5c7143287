#include "lapfov/control/ur5.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace lapfov::control {

namespace {
bool all_finite(const Vec6& v) {
  return v.allFinite();
}
}  // namespace

void JointLimits::validate() const {
  if (!all_finite(q_min_rad) || !all_finite(q_max_rad) || !all_finite(qd_max_radps))
    throw std::invalid_argument("joint limits: non-finite value");
  for (int i = 0; i < 6; ++i) {
    if (!(q_min_rad(i) < q_max_rad(i)))
      throw std::invalid_argument("joint limits: q_min >= q_max on joint " + std::to_string(i));
    if (!(qd_max_radps(i) > 0.0))
      throw std::invalid_argument("joint limits: qd_max must be > 0 on joint " + std::to_string(i));
    if (!(2.0 * margin_rad < q_max_rad(i) - q_min_rad(i)))
      throw std::invalid_argument("joint limits: margin_rad too large for joint " +
                                  std::to_string(i));
  }
  if (!(margin_rad >= 0.0)) throw std::invalid_argument("joint limits: margin_rad must be >= 0");
}

void DlsOptions::validate() const {
  if (!(sigma_threshold > 0.0)) throw std::invalid_argument("dls: sigma_threshold must be > 0");
  if (!(lambda_max >= 0.0)) throw std::invalid_argument("dls: lambda_max must be >= 0");
}

void Ur5Model::validate() const {
  limits.validate();
  dls.validate();
}

void ur5_forward_all(const Ur5Model& model, const Vec6& q_rad,
                     std::array<Mat4, 7>& T_base_i) noexcept {
  T_base_i[0].setIdentity();
  for (int i = 0; i < 6; ++i) {
    const double ct = std::cos(q_rad(i)), st = std::sin(q_rad(i));
    const double ca = std::cos(model.dh.alpha_rad[i]), sa = std::sin(model.dh.alpha_rad[i]);
    const double a = model.dh.a_m[i], d = model.dh.d_m[i];
    Mat4 A;
    A << ct, -st * ca, st * sa, a * ct,  //
        st, ct * ca, -ct * sa, a * st,   //
        0.0, sa, ca, d,                  //
        0.0, 0.0, 0.0, 1.0;
    T_base_i[i + 1] = T_base_i[i] * A;
  }
}

Mat4 ur5_forward(const Ur5Model& model, const Vec6& q_rad) noexcept {
  std::array<Mat4, 7> T;
  ur5_forward_all(model, q_rad, T);
  return T[6];
}

Mat6 ur5_jacobian(const Ur5Model& model, const Vec6& q_rad) noexcept {
  std::array<Mat4, 7> T;
  ur5_forward_all(model, q_rad, T);
  const Vec3 p_e = T[6].topRightCorner<3, 1>();
  Mat6 J;
  for (int i = 0; i < 6; ++i) {
    // Revolute joint i turns about z of DH frame i (0-based), located at that frame's origin.
    const Vec3 z = T[i].block<3, 1>(0, 2);
    const Vec3 p = T[i].topRightCorner<3, 1>();
    J.block<3, 1>(0, i) = z.cross(p_e - p);
    J.block<3, 1>(3, i) = z;
  }
  return J;
}

Mat6 dls_inverse(const Mat6& J, const DlsOptions& opt, double* sigma_min) noexcept {
  // J J^T = U diag(sigma^2) U^T (symmetric eigen-decomposition: ~3x cheaper than a 6x6 Jacobi
  // SVD), so the damped inverse J^T (J J^T + lambda^2 I)^-1 = J^T U diag(1/(sigma^2+lambda^2)) U^T.
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(J * J.transpose());
  const Vec6 s2 = eig.eigenvalues().cwiseMax(0.0);  // ascending
  const double s_min = std::sqrt(s2(0));
  if (sigma_min) *sigma_min = s_min;
  double lambda2 = 0.0;
  if (s_min < opt.sigma_threshold) {
    const double r = s_min / opt.sigma_threshold;
    lambda2 = (1.0 - r * r) * opt.lambda_max * opt.lambda_max;
  }
  Vec6 inv;
  // Without damping, directions with sigma ~ 0 are dropped (as a truncated SVD would).
  const double floor = 1e-24 * std::max(1.0, s2(5));
  for (int i = 0; i < 6; ++i) {
    const double den = s2(i) + lambda2;
    inv(i) = den > floor ? 1.0 / den : 0.0;
  }
  const Mat6& U = eig.eigenvectors();
  return J.transpose() * (U * inv.asDiagonal() * U.transpose());
}

Vec6 dls_joint_velocity(const Mat6& J, const Vec6& twist, const DlsOptions& opt,
                        double* sigma_min) noexcept {
  return dls_inverse(J, opt, sigma_min) * twist;
}

bool within_position_limits(const JointLimits& limits, const Vec6& q_rad) noexcept {
  return (q_rad.array() >= limits.q_min_rad.array()).all() &&
         (q_rad.array() <= limits.q_max_rad.array()).all();
}

Vec6 pose_error_base(const Mat4& T_base_target, const Mat4& T_base_ee) noexcept {
  Vec6 e;
  e.head<3>() = T_base_target.topRightCorner<3, 1>() - T_base_ee.topRightCorner<3, 1>();
  e.tail<3>() = core::log_so3(T_base_target.topLeftCorner<3, 3>() *
                              T_base_ee.topLeftCorner<3, 3>().transpose());
  return e;
}

IkResult ur5_inverse_numeric(const Ur5Model& model, const Mat4& T_base_ee_target,
                             const Vec6& q_seed, int max_iterations, double tol_m) noexcept {
  IkResult r;
  r.q_rad = q_seed;
  DlsOptions dls = model.dls;
  for (r.iterations = 0; r.iterations < max_iterations; ++r.iterations) {
    const Vec6 e = pose_error_base(T_base_ee_target, ur5_forward(model, r.q_rad));
    r.position_error_m = e.head<3>().norm();
    r.rotation_error_rad = e.tail<3>().norm();
    if (r.position_error_m < tol_m && r.rotation_error_rad < tol_m) {
      r.converged = true;
      break;
    }
    // Limit the step so the Newton iteration stays in the linear region.
    Vec6 step = e;
    const double n = step.norm();
    if (n > 0.2) step *= 0.2 / n;
    r.q_rad += dls_joint_velocity(ur5_jacobian(model, r.q_rad), step, dls);
  }
  return r;
}

}  // namespace lapfov::control
