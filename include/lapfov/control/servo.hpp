#pragma once
// The paper's null-space RCM visual servo (§II-C.2, SPEC §9), Pinocchio-style: an immutable
// `ServoModel` (gains, trocar point, intrinsics, orientation reference) and a `ServoData` that
// holds every intermediate (J_img, J_d, J_fov, J_fov^+, N, errors). `servo_tick` is fixed-size,
// allocation-free and noexcept (tests/control/test_malloc_guard.cpp proves it).
//
// Frames (SPEC §1): `cam` = OpenCV optical frame, scope axis = +z_cam (0 degree scope). The `rcm`
// frame has the camera's orientation and sits on the scope axis at the point nearest the trocar.
// The 6-dof RCM twist [v_x v_y | v_z w_x w_y w_z] is expressed in `rcm` at its origin:
// v_x, v_y move the axis sideways (RCM error correction), v_z inserts/retracts along the scope,
// w rotates about the trocar. See docs/control_derivation.md for the signs.
//
// Usage:
// \code
//   ServoModel model;                         // paper gains, MRC
//   model.camera = cam; model.p_base_trocar = p; model.T_ee_cam = T_ee_cam;
//   model.T_base_nls = T_base_cam_at_startup;
//   model.validate();
//   ServoData data;
//   ServoInput in;                            // measured tip pixel/depth, target, T_base_ee, A
//   if (servo_tick(model, data, in) == ServoStatus::kOk) send(data.twist_base_ee);
// \endcode
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "lapfov/control/types.hpp"
#include "lapfov/core/camera.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::control {

enum class OrientationMode : std::uint8_t { kNone, kIvp, kMrc };
/// kFull: J_fov = L_p J_de, the exact image Jacobian of the 4-dof RCM motion (translation *and*
/// rotation columns of the interaction matrix). kPaper: J_fov = J_img J_d with J_img the first
/// three columns only (the paper's text); the camera's own rotation is then left out of the model.
enum class ImageJacobian : std::uint8_t { kFull, kPaper };

const char* to_string(OrientationMode m) noexcept;
const char* to_string(ImageJacobian j) noexcept;
/// Parses "none|ivp|mrc" / "full|paper"; throws std::invalid_argument otherwise.
OrientationMode parse_orientation_mode(const std::string& s);
ImageJacobian parse_image_jacobian(const std::string& s);

/// Gains of the null-space controller; defaults are the paper's (§III-A).
struct ServoGains {
  /// Diagonal of K_s, on the 4-dof RCM twist [v_z, w_x, w_y, w_z] of the image task
  /// (v_z [m/s] and w [rad/s] per unit normalised image error). 3e-3 on v_z keeps insertion out of
  /// the image task: depth is the null-space task's job.
  Vec4 K_s{3e-3, 1.0, 1.0, 1.0};
  Vec2 K_r{0.5, 0.5};    ///< RCM error gain [1/s]
  double k_theta = 1.0;  ///< roll gain [1/s]
  /// Integral roll gain [1/s^2]; 0 = the paper's P-law. A moving view keeps creating
  /// misorientation at a rate set by the pivot speed, which a P-loop follows with a lag of
  /// rate / k_theta; the integral removes that lag (docs/results/control.md). Needs in.dt_s > 0.
  double ki_theta = 0.0;
  double k_d = 0.1;  ///< depth gain [1/s]
  /// Length unit of v_z inside the 4-dof task space u~ = [v_z / unit, w] in which J_fov^+,
  /// J_de^+, N and K_s act [m]. The pseudo-inverses are minimum-norm in u~, so the unit sets how
  /// "expensive" insertion is against rotation. 1e-3 (mm/s against rad/s, our reading of the
  /// paper's gains) keeps insertion out of the image task and the depth task nearly unprojected;
  /// 1.0 is the literal SI reading (configs/servo_sim_paper_si.yaml), under which the image task
  /// converges 5-10x slower off-centre (docs/control_derivation.md §6).
  double insertion_unit_m = 1e-3;
  /// Damping of J_fov^+ in the image task (normalised image units; J_fov entries are O(1)).
  /// The null-space projector always uses the exact pseudo-inverse.
  double fov_pinv_damping = 0.0;
  void validate() const;
};

struct ServoModel {
  ServoGains gains;
  OrientationMode orientation = OrientationMode::kMrc;
  ImageJacobian jacobian = ImageJacobian::kFull;
  core::PinholeCamera camera;                 ///< intrinsics of the measured tip pixel
  Vec3 p_base_trocar = Vec3::Zero();          ///< fixed trocar (RCM) point in base [m]
  Mat4 T_ee_cam = Mat4::Identity();           ///< hand-eye: camera in the flange frame
  Mat4 T_base_nls = Mat4::Identity();         ///< natural line of sight (IVP reference)
  double min_depth_m = 0.005;                 ///< tip closer than this: refuse to servo
  double max_theta_rad = 0.7853981633974483;  ///< |theta*| is clipped to this before the gain
  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

/// One control-period input. Pixels are raw (distorted) image coordinates of `model.camera`.
struct ServoInput {
  Mat4 T_base_ee = Mat4::Identity();  ///< measured flange pose
  Vec2 tip_px = Vec2::Zero();         ///< measured tool-tip pixel [px]
  double tip_depth_m = 0.1;           ///< estimated tip z-depth in cam [m]
  double dt_s = 0.0;                  ///< control period [s] (only the roll integral uses it)
  Vec2 target_px = Vec2::Zero();      ///< target pixel [px]
  double target_depth_m = 0.1;        ///< target depth [m]
  /// MRC only: affine map (normalised coordinates) from the current view to the nls view.
  Eigen::Matrix2d A_cam_to_nls = Eigen::Matrix2d::Identity();
  bool affine_valid = false;
};

enum class ServoStatus : std::uint8_t {
  kOk,
  kNonFiniteInput,  ///< NaN/Inf in the input: zero twist
  kTipTooClose,     ///< depth below min_depth_m: zero twist
  kNoOrientation,   ///< MRC without a valid affine map: theta* = 0 this tick, twist still valid
};

/// Every buffer of one tick (sized at compile time).
struct ServoData {
  // geometry
  Mat4 T_base_cam = Mat4::Identity();
  Mat4 T_base_rcm = Mat4::Identity();
  Vec3 p_cam_trocar = Vec3::Zero();  ///< trocar in cam [m]
  double insertion_m = 0.0;          ///< distance lens -> RCM origin along the axis [m]
  // errors
  Vec2 e_r_m = Vec2::Zero();          ///< RCM error: axis point minus trocar, in rcm (x, y) [m]
  Vec2 x_tip = Vec2::Zero();          ///< tip, normalised coordinates
  Vec2 x_target = Vec2::Zero();       ///< target, normalised coordinates
  Vec2 e_p = Vec2::Zero();            ///< x_tip - x_target (normalised)
  Vec2 e_p_px = Vec2::Zero();         ///< tip_px - target_px [px]
  double e_d_m = 0.0;                 ///< d_tool - d_target [m]
  double theta_star_rad = 0.0;        ///< roll the orientation task asks for [rad]
  double theta_integral_rad_s = 0.0;  ///< integral of theta* (state of the ki_theta term) [rad s]
  double lyapunov_V = 0.0;            ///< 1/2 |e_r|^2 + 1/2 |e_p|^2 + 1/2 e_d^2 (paper)
  // Jacobians
  Eigen::Matrix<double, 2, 6> L_p =
      Eigen::Matrix<double, 2, 6>::Zero();  ///< point interaction matrix [v; w] (normalised)
  Eigen::Matrix<double, 3, 4> J_d =
      Eigen::Matrix<double, 3, 4>::Zero();  ///< [e3 | skew(t_cam->rcm)]: cam linear velocity
  Eigen::Matrix<double, 6, 4> J_de =
      Eigen::Matrix<double, 6, 4>::Zero();  ///< [J_d; J_e]: cam twist from the 4-dof RCM twist
  Eigen::Matrix<double, 4, 6> J_de_pinv = Eigen::Matrix<double, 4, 6>::Zero();
  Eigen::Matrix<double, 2, 4> J_fov = Eigen::Matrix<double, 2, 4>::Zero();
  Eigen::Matrix<double, 4, 2> J_fov_pinv = Eigen::Matrix<double, 4, 2>::Zero();
  Eigen::Matrix4d N = Eigen::Matrix4d::Zero();  ///< I4 - J_fov^+ J_fov
  // commands
  // 4-dof task-space commands, in the scaled u~ = [v_z / insertion_unit_m, w] like the Jacobians.
  Vec4 u_image = Vec4::Zero();         ///< -K_s J_fov^+ e_p
  Vec4 u_null = Vec4::Zero();          ///< -N J_de^+ [0 0 v_c | 0 0 w_c]
  Vec6 twist_rcm = Vec6::Zero();       ///< [v; w] of the rcm frame, in rcm
  Vec6 twist_base_ee = Vec6::Zero();   ///< [v; w] of the flange origin, in base (speedl)
  Vec6 twist_base_cam = Vec6::Zero();  ///< [v; w] of the camera origin, in base
  ServoStatus status = ServoStatus::kOk;
};

/// Point interaction matrix for normalised image point (x, y) at depth Z, camera twist [v; w]
/// in cam (Chaumette & Hutchinson 2006): xdot = L_p [v; w] for a static point.
Eigen::Matrix<double, 2, 6> point_interaction_matrix(double x, double y, double Z_m) noexcept;

/// RCM geometry and error only (also used by loggers and the safety layer).
void rcm_geometry(const ServoModel& model, const Mat4& T_base_cam, ServoData& data) noexcept;

/// One control tick (paper Eq. 5-6). Writes everything into `data`; never throws, never allocates.
ServoStatus servo_tick(const ServoModel& model, ServoData& data, const ServoInput& in) noexcept;

}  // namespace lapfov::control
