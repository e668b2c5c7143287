#pragma once
// One control period (SPEC §9): the MRC affine map of the reference plane, the null-space RCM
// servo tick, the UR5 Jacobian and the safety limiter, in that order. Every closed loop of the
// project runs exactly this function: `deploy`'s control thread, `servo_sim`'s geometric loop and
// `bench_control`. Fixed-size, allocation-free and noexcept (tests/control/test_malloc_guard.cpp).
//
//   lapfov::control::ControlModel model{servo_model, ur5, reference_grid(...)};
//   lapfov::control::ControlData data(limits);
//   for (each tick) {
//     const ControlOutput out = control_period(model, data, {T_base_ee, q, dt}, measurement);
//     robot.speedl(out.safety.twist_base_ee);
//   }
#include <limits>

#include "lapfov/control/orientation.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/control/ur5.hpp"

namespace lapfov::control {

/// What stays fixed over a run.
struct ControlModel {
  ServoModel servo;     ///< gains, camera, trocar, hand-eye, nls view
  Ur5Model ur5;         ///< kinematics and joint limits
  ReferencePoints ref;  ///< reference points of the misorientation metric / MRC
};

/// What a period changes: the servo's buffers and integral state, and the limiter's state.
struct ControlData {
  explicit ControlData(const SafetyLimits& limits) : limiter(limits) {}
  ServoData servo;
  SafetyLimiter limiter;
};

/// The robot's state at the start of the period.
struct ControlState {
  Mat4 T_base_ee = Mat4::Identity();  ///< measured flange pose
  Vec6 q_rad = Vec6::Zero();          ///< measured joints [rad]
  double dt_s = 0.008;                ///< control period [s]
};

/// The latest tip measurement and its target. `age_s` drives the limiter's watchdog: a period
/// with no measurement yet passes +inf (the limiter then decelerates to zero).
struct TipMeasurement {
  Vec2 tip_px = Vec2::Zero();
  double tip_depth_m = 0.1;
  Vec2 target_px = Vec2::Zero();
  double target_depth_m = 0.1;
  double age_s = std::numeric_limits<double>::infinity();
  /// No measurement: the principal point at the target, so the servo asks for nothing.
  static TipMeasurement none(const core::PinholeCamera& cam) noexcept;
};

struct ControlOutput {
  SafetyOutput safety;  ///< the command to send and the limiter's verdict
  ServoStatus servo_status = ServoStatus::kOk;
  Mat4 T_base_cam = Mat4::Identity();
  bool affine_ok = false;           ///< the reference plane's affine map was fitted
  double misorientation_rad = 0.0;  ///< |phi| of that map (NaN when !affine_ok)
};

/// One period. Never throws, never allocates; the twist the servo requested stays in
/// `data.servo.twist_base_ee`, the limited command is `out.safety.twist_base_ee`.
ControlOutput control_period(const ControlModel& model, ControlData& data,
                             const ControlState& state, const TipMeasurement& m) noexcept;

}  // namespace lapfov::control
