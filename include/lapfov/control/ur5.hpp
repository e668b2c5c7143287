#pragma once
// UR5 kinematics: standard Denavit-Hartenberg forward kinematics, the geometric Jacobian of the
// flange (tool0) in `base`, damped-least-squares inversion near singularities, joint limits.
//
// This lives in the control layer (not sim, as SPEC §2's table has it) because both the safety
// limiter (control) and the robot layer's simulated backend need it, and control must stay
// Eigen-only; see docs/control_derivation.md.
//
// Usage:
// \code
//   lapfov::control::Ur5Model ur5;                 // UR5 DH parameters, UR5 joint limits
//   Vec6 q = ...;                                  // joint angles [rad]
//   Mat4 T_base_ee = lapfov::control::ur5_forward(ur5, q);
//   Mat6 J = lapfov::control::ur5_jacobian(ur5, q);  // [v; w] of the flange origin, in base
//   Vec6 qd = lapfov::control::dls_joint_velocity(J, twist_base_ee, ur5.dls);
// \endcode
#include <array>
#include <string>

#include <Eigen/Core>

#include "lapfov/control/types.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::control {

/// Standard DH parameters of one arm: A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
struct DhParameters {
  std::array<double, 6> d_m{0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823};  ///< [m]
  std::array<double, 6> a_m{0.0, -0.425, -0.39225, 0.0, 0.0, 0.0};          ///< [m]
  std::array<double, 6> alpha_rad{1.5707963267948966,  0.0, 0.0, 1.5707963267948966,
                                  -1.5707963267948966, 0.0};  ///< [rad]
};

/// Joint position and velocity limits. UR5 defaults: +-2 pi on every joint, 180 deg/s.
struct JointLimits {
  Vec6 q_min_rad = Vec6::Constant(-2.0 * 3.14159265358979323846);
  Vec6 q_max_rad = Vec6::Constant(2.0 * 3.14159265358979323846);
  Vec6 qd_max_radps = Vec6::Constant(3.14159265358979323846);
  /// Soft band inside the position limits: a joint may not move further towards a limit once
  /// it is closer than this [rad].
  double margin_rad = 0.05;
  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

/// Damped least squares (Nakamura & Hanafusa 1986; Chiaverini 1997): the damping grows as the
/// smallest singular value falls below `sigma_threshold`, lambda^2 = (1 - (s/eps)^2) lambda_max^2.
struct DlsOptions {
  double sigma_threshold = 0.04;  ///< eps: smallest singular value where damping starts [-]
  double lambda_max = 0.04;       ///< damping at a singularity [-]
  void validate() const;
};

struct Ur5Model {
  DhParameters dh;
  JointLimits limits;
  DlsOptions dls;
  void validate() const;
};

/// Poses of all DH frames: T_base_i[0] = identity (frame 0), T_base_i[6] = flange (tool0).
void ur5_forward_all(const Ur5Model& model, const Vec6& q_rad,
                     std::array<Mat4, 7>& T_base_i) noexcept;
/// Flange pose T_base_ee.
Mat4 ur5_forward(const Ur5Model& model, const Vec6& q_rad) noexcept;
/// Geometric Jacobian: [v; w] (linear velocity of the flange origin, angular velocity), both in
/// base, equals J * qdot.
Mat6 ur5_jacobian(const Ur5Model& model, const Vec6& q_rad) noexcept;

/// Damped least-squares inverse of J (6x6); `sigma_min` (if given) receives J's smallest
/// singular value.
Mat6 dls_inverse(const Mat6& J, const DlsOptions& opt, double* sigma_min = nullptr) noexcept;

/// Joint velocities for an end-effector twist [v; w] in base via damped least squares.
/// `sigma_min` (if given) receives the smallest singular value of J.
Vec6 dls_joint_velocity(const Mat6& J, const Vec6& twist, const DlsOptions& opt,
                        double* sigma_min = nullptr) noexcept;

/// True when every joint lies inside [q_min, q_max].
bool within_position_limits(const JointLimits& limits, const Vec6& q_rad) noexcept;

/// Pose error [p_target - p; log(R_target R^T)] in base (position [m], rotation vector [rad]).
Vec6 pose_error_base(const Mat4& T_base_target, const Mat4& T_base_ee) noexcept;

struct IkResult {
  Vec6 q_rad = Vec6::Zero();
  bool converged = false;
  int iterations = 0;
  double position_error_m = 0.0;
  double rotation_error_rad = 0.0;
};
/// Numerical inverse kinematics (damped Newton from `q_seed`). For start-up poses, not for the
/// servo loop.
IkResult ur5_inverse_numeric(const Ur5Model& model, const Mat4& T_base_ee_target,
                             const Vec6& q_seed, int max_iterations = 200,
                             double tol_m = 1e-10) noexcept;

}  // namespace lapfov::control
