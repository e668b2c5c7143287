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

  // ServoInput: flange pose, tip pixel and depth, dt, target pixel and depth, MRC affine map.
  const ServoInput in{state.T_base_ee, m.tip_px,         m.tip_depth_m, state.dt_s,
                      m.target_px,     m.target_depth_m, fit.A,         fit.ok};
  out.servo_status = servo_tick(model.servo, data.servo, in);

  // The limiter treats a non-finite age as a fault: "never measured" is an age past any limit.
  const double age_s = std::isfinite(m.age_s) ? m.age_s : 1e9;
  const SafetyInput sin{data.servo.twist_base_ee, state.q_rad, ur5_jacobian(model.ur5, state.q_rad),
                        data.servo.e_r_m.norm(),  age_s,       state.dt_s};
  out.safety = data.limiter.step(sin);
  return out;
}

}  // namespace lapfov::control
