#include "lapfov/control/control_period.hpp"

#include <cmath>

namespace lapfov::control {

TipMeasurement TipMeasurement::none(const core::PinholeCamera& cam) noexcept {
  TipMeasurement m;
  m.tip_px = Vec2(cam.cx, cam.cy);
  m.target_px = m.tip_px;
  m.tip_depth_m = m.target_depth_m = 0.1;
  m.age_s = std::numeric_limits<double>::infinity();
  return m;
}

ControlOutput control_period(const ControlModel& model, ControlData& data,
                             const ControlState& state, const TipMeasurement& m) noexcept {
  ControlOutput out;
  out.T_base_cam = state.T_base_ee * model.servo.T_ee_cam;
  const AffineFit fit = affine_between_views(out.T_base_cam, model.servo.T_base_nls, model.ref);
  out.affine_ok = fit.ok;
  out.misorientation_rad =
      fit.ok ? std::abs(misorientation_rad(fit.A)) : std::numeric_limits<double>::quiet_NaN();

  ServoInput in;
  in.T_base_ee = state.T_base_ee;
  in.tip_px = m.tip_px;
  in.tip_depth_m = m.tip_depth_m;
  in.target_px = m.target_px;
  in.target_depth_m = m.target_depth_m;
  in.dt_s = state.dt_s;
  in.A_cam_to_nls = fit.A;
  in.affine_valid = fit.ok;
  out.servo_status = servo_tick(model.servo, data.servo, in);

  SafetyInput sin;
  sin.twist_base_ee = data.servo.twist_base_ee;
  sin.q_rad = state.q_rad;
  sin.J_base_ee = ur5_jacobian(model.ur5, state.q_rad);
  sin.rcm_error_m = data.servo.e_r_m.norm();
  // The limiter treats a non-finite age as a fault: "never measured" is an age past any limit.
  sin.measurement_age_s = std::isfinite(m.age_s) ? m.age_s : 1e9;
  sin.dt_s = state.dt_s;
  out.safety = data.limiter.step(sin);
  return out;
}

}  // namespace lapfov::control
