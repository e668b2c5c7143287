#include "lapfov/control/servo.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "lapfov/control/orientation.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/core/linalg.hpp"

namespace lapfov::control {

namespace {
constexpr const char* kOrientationNames[] = {"none", "ivp", "mrc"};
constexpr const char* kJacobianNames[] = {"full", "paper"};
}  // namespace

const char* to_string(OrientationMode m) noexcept {
  return core::enum_name(m, kOrientationNames);
}
const char* to_string(ImageJacobian j) noexcept {
  return core::enum_name(j, kJacobianNames);
}

OrientationMode parse_orientation_mode(const std::string& s) {
  return core::enum_parse<OrientationMode>(s, kOrientationNames, "orientation mode");
}
ImageJacobian parse_image_jacobian(const std::string& s) {
  return core::enum_parse<ImageJacobian>(s, kJacobianNames, "image jacobian");
}

void ServoGains::validate() const {
  if (!((K_s.array() >= 0.0).all() && K_s.allFinite()))
    throw std::invalid_argument("servo gains: K_s must be finite and >= 0");
  if (!((K_r.array() >= 0.0).all() && K_r.allFinite()))
    throw std::invalid_argument("servo gains: K_r must be finite and >= 0");
  if (!(k_theta >= 0.0 && std::isfinite(k_theta)))
    throw std::invalid_argument("servo gains: k_theta must be finite and >= 0");
  if (!(ki_theta >= 0.0 && std::isfinite(ki_theta)))
    throw std::invalid_argument("servo gains: ki_theta must be finite and >= 0");
  if (!(k_d >= 0.0 && std::isfinite(k_d)))
    throw std::invalid_argument("servo gains: k_d must be finite and >= 0");
  if (!(insertion_unit_m > 0.0 && std::isfinite(insertion_unit_m)))
    throw std::invalid_argument("servo gains: insertion_unit_m must be finite and > 0");
  if (!(fov_pinv_damping >= 0.0 && std::isfinite(fov_pinv_damping)))
    throw std::invalid_argument("servo gains: fov_pinv_damping must be finite and >= 0");
}

void ServoModel::validate() const {
  gains.validate();
  if (!(camera.fx > 0.0 && camera.fy > 0.0))
    throw std::invalid_argument("servo model: camera focal lengths must be > 0");
  if (!p_base_trocar.allFinite())
    throw std::invalid_argument("servo model: p_base_trocar must be finite");
  std::string why;
  if (!core::is_rigid(T_ee_cam, 1e-6, &why))
    throw std::invalid_argument("servo model: T_ee_cam is not rigid: " + why);
  if (!core::is_rigid(T_base_nls, 1e-6, &why))
    throw std::invalid_argument("servo model: T_base_nls is not rigid: " + why);
  if (!(min_depth_m > 0.0)) throw std::invalid_argument("servo model: min_depth_m must be > 0");
  if (!(max_theta_rad > 0.0)) throw std::invalid_argument("servo model: max_theta_rad must be > 0");
}

Eigen::Matrix<double, 2, 6> point_interaction_matrix(double x, double y, double Z) noexcept {
  Eigen::Matrix<double, 2, 6> L;
  const double iz = 1.0 / Z;
  L << -iz, 0.0, x * iz, x * y, -(1.0 + x * x), y,  //
      0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x;
  return L;
}

void rcm_geometry(const ServoModel& model, const Mat4& T_base_cam, ServoData& d) noexcept {
  d.T_base_cam = T_base_cam;
  const Mat3 R = T_base_cam.topLeftCorner<3, 3>();
  const Vec3 o = T_base_cam.topRightCorner<3, 1>();
  d.p_cam_trocar = R.transpose() * (model.p_base_trocar - o);
  // The rcm origin is the axis point at the trocar's depth: (0, 0, z_trocar) in cam. The paper's
  // e_r is the offset of that axis point from the trocar, so that v_xy = -K_r e_r closes it.
  d.e_r_m = -d.p_cam_trocar.head<2>();
  d.insertion_m = -d.p_cam_trocar.z();
  d.T_base_rcm.topLeftCorner<3, 3>() = R;
  d.T_base_rcm.topRightCorner<3, 1>() = o + R.col(2) * d.p_cam_trocar.z();
  d.T_base_rcm.row(3) << 0.0, 0.0, 0.0, 1.0;
}

namespace {

void zero_command(ServoData& d) noexcept {
  d.u_image.setZero();
  d.u_null.setZero();
  d.twist_rcm.setZero();
  d.twist_base_ee.setZero();
  d.twist_base_cam.setZero();
}

bool finite_input(const ServoInput& in) noexcept {
  return in.T_base_ee.allFinite() && in.tip_px.allFinite() && std::isfinite(in.tip_depth_m) &&
         in.target_px.allFinite() && std::isfinite(in.target_depth_m) &&
         (!in.affine_valid || in.A_cam_to_nls.allFinite());
}

Vec2 normalised(const core::PinholeCamera& c, const Vec2& uv) noexcept {
  const Vec2 xd((uv.x() - c.cx) / c.fx, (uv.y() - c.cy) / c.fy);
  return c.undistort(xd);
}

}  // namespace

ServoStatus servo_tick(const ServoModel& model, ServoData& d, const ServoInput& in) noexcept {
  if (!finite_input(in)) {
    zero_command(d);
    return d.status = ServoStatus::kNonFiniteInput;
  }
  rcm_geometry(model, in.T_base_ee * model.T_ee_cam, d);
  const Mat3 R_base_rcm = d.T_base_rcm.topLeftCorner<3, 3>();

  const ServoGains& g = model.gains;
  d.x_tip = normalised(model.camera, in.tip_px);
  d.x_target = normalised(model.camera, in.target_px);
  d.e_p = d.x_tip - d.x_target;
  d.e_p_px = in.tip_px - in.target_px;
  d.e_d_m = in.tip_depth_m - in.target_depth_m;
  d.lyapunov_V = 0.5 * (d.e_r_m.squaredNorm() + d.e_p.squaredNorm() + d.e_d_m * d.e_d_m);
  if (!(in.tip_depth_m >= model.min_depth_m)) {
    zero_command(d);
    return d.status = ServoStatus::kTipTooClose;
  }

  // Camera twist from the 4-dof RCM twist u = [v_z, w]: the camera sits at t = p_cam - p_rcm =
  // (0, 0, L) in rcm, so v_cam = v_z e3 + w x t = v_z e3 + skew(p_rcm - p_cam) w (paper's J_d with
  // ^r t_c = p_rcm - p_cam = (0, 0, -L)), w_cam = w (J_e).
  const Vec3 t_cam_to_rcm(0.0, 0.0, -d.insertion_m);
  // Column 0 is per `insertion_unit_m` of insertion (the scaled twist u~, see ServoGains).
  d.J_d.col(0) = Vec3::UnitZ() * g.insertion_unit_m;
  d.J_d.rightCols<3>() = core::skew(t_cam_to_rcm);
  d.J_de.topRows<3>() = d.J_d;
  d.J_de.bottomRows<3>() << Vec3::Zero(), Mat3::Identity();
  d.J_de_pinv = core::damped_pinv_tall<6, 4>(d.J_de);

  d.L_p = point_interaction_matrix(d.x_tip.x(), d.x_tip.y(), in.tip_depth_m);
  if (model.jacobian == ImageJacobian::kFull)
    d.J_fov.noalias() = d.L_p * d.J_de;
  else
    d.J_fov.noalias() = d.L_p.leftCols<3>() * d.J_d;
  // N must be an exact projector (J_fov N = 0) or the secondary task leaks into the image: it is
  // built from the undamped J_fov^+; damping (if configured) only softens the primary task. J_fov
  // has rank 2 whenever the tip is in front of the lens (w_x, w_y always move it); the fallback
  // damping only guards a numerically singular J_fov J_fov^T.
  const double det = (d.J_fov * d.J_fov.transpose()).determinant();
  const double lambda_null = det > 1e-16 ? 0.0 : 1e-6;
  const Eigen::Matrix<double, 4, 2> J_fov_pinv_exact =
      core::damped_pinv_wide<2, 4>(d.J_fov, lambda_null);
  d.N = Eigen::Matrix4d::Identity() - J_fov_pinv_exact * d.J_fov;
  d.J_fov_pinv = g.fov_pinv_damping > 0.0
                     ? core::damped_pinv_wide<2, 4>(d.J_fov, g.fov_pinv_damping)
                     : J_fov_pinv_exact;

  // Orientation task: theta* is the roll about +z_cam the task asks for.
  d.status = ServoStatus::kOk;
  switch (model.orientation) {
    case OrientationMode::kNone:
      d.theta_star_rad = 0.0;
      break;
    case OrientationMode::kIvp:
      d.theta_star_rad = ivp_theta(R_base_rcm, model.T_base_nls.topLeftCorner<3, 3>().col(1));
      break;
    case OrientationMode::kMrc:
      if (in.affine_valid) {
        d.theta_star_rad = mrc_theta(in.A_cam_to_nls);
      } else {
        d.theta_star_rad = 0.0;
        d.status = ServoStatus::kNoOrientation;
      }
      break;
  }
  d.theta_star_rad = std::clamp(d.theta_star_rad, -model.max_theta_rad, model.max_theta_rad);

  // Paper Eq. 5 with v_c = -k_d e_d, w_c = -k_theta theta*. With the minus in front of the null
  // term the camera moves +z (forward, OpenCV) at k_d e_d when the tool is too far, and rolls by
  // +k_theta theta*: both errors decay (docs/control_derivation.md §4).
  const double v_c = -g.k_d * d.e_d_m;
  double roll_cmd = g.k_theta * d.theta_star_rad;
  if (g.ki_theta > 0.0 && model.orientation != OrientationMode::kNone &&
      d.status == ServoStatus::kOk && in.dt_s > 0.0) {
    // Anti-windup: the integral alone may ask for at most k_theta * max_theta_rad.
    const double cap = g.k_theta * model.max_theta_rad / g.ki_theta;
    d.theta_integral_rad_s =
        std::clamp(d.theta_integral_rad_s + d.theta_star_rad * in.dt_s, -cap, cap);
    roll_cmd += g.ki_theta * d.theta_integral_rad_s;
  }
  const double w_c = -roll_cmd;
  Vec6 s;
  s << 0.0, 0.0, v_c, 0.0, 0.0, w_c;
  d.u_image.noalias() = -(g.K_s.asDiagonal() * (d.J_fov_pinv * d.e_p));
  d.u_null.noalias() = -(d.N * (d.J_de_pinv * s));
  Vec4 u = d.u_image + d.u_null;
  u(0) *= g.insertion_unit_m;  // u~ -> SI
  d.twist_rcm << -g.K_r.cwiseProduct(d.e_r_m), u;

  // Paper Eq. 6: twist of the rcm origin -> twist of a point rigidly attached to the scope:
  // v_point = v_rcm + w x (p_point - p_rcm), then rotate into base.
  const Vec3 v_r = d.twist_rcm.head<3>(), w_r = d.twist_rcm.tail<3>();
  const Vec3 p_rcm = d.T_base_rcm.topRightCorner<3, 1>();
  const Vec3 r_rcm_ee = R_base_rcm.transpose() * (in.T_base_ee.topRightCorner<3, 1>() - p_rcm);
  const Vec3 w_base = R_base_rcm * w_r;
  d.twist_base_ee.head<3>() = R_base_rcm * (v_r + w_r.cross(r_rcm_ee));
  d.twist_base_ee.tail<3>() = w_base;
  d.twist_base_cam.head<3>() = R_base_rcm * (v_r - w_r.cross(t_cam_to_rcm));
  d.twist_base_cam.tail<3>() = w_base;
  return d.status;
}

}  // namespace lapfov::control
