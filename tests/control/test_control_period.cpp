// control_period: the same command as the period assembled by hand (affine fit -> servo tick ->
// Jacobian -> limiter), the watchdog on a missing measurement, a non-finite tip.
#include <gtest/gtest.h>

#include <cmath>

#include "lapfov/control/control_period.hpp"
#include "servo_fixture.hpp"

using namespace lapfov::control;
using namespace lapfov::control::testing;
namespace core = lapfov::core;

using Period = PeriodFixture;

TEST(ControlPeriod, EqualsThePeriodAssembledByHand) {
  Period p;
  // A camera rolled off the nls view, so MRC asks for a roll and the affine map matters.
  const Mat4 roll =
      core::make_transform(Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix(), Vec3::Zero());
  p.model.servo.T_base_nls = p.s.T_base_cam0 * roll;
  ControlData data{SafetyLimits{}};
  SafetyLimiter limiter{SafetyLimits{}};
  ServoData sd;
  for (int k = 0; k < 20; ++k) {
    const ControlOutput out = control_period(p.model, data, p.state, p.m);
    const Mat4 T_base_cam = p.state.T_base_ee * p.model.servo.T_ee_cam;
    const AffineFit fit = affine_between_views(T_base_cam, p.model.servo.T_base_nls, p.model.ref);
    ServoInput in;
    in.T_base_ee = p.state.T_base_ee;
    in.tip_px = p.m.tip_px;
    in.tip_depth_m = p.m.tip_depth_m;
    in.target_px = p.m.target_px;
    in.target_depth_m = p.m.target_depth_m;
    in.dt_s = p.state.dt_s;
    in.A_cam_to_nls = fit.A;
    in.affine_valid = fit.ok;
    const ServoStatus st = servo_tick(p.model.servo, sd, in);
    SafetyInput sin;
    sin.twist_base_ee = sd.twist_base_ee;
    sin.q_rad = p.state.q_rad;
    sin.J_base_ee = ur5_jacobian(p.model.ur5, p.state.q_rad);
    sin.rcm_error_m = sd.e_r_m.norm();
    sin.measurement_age_s = p.m.age_s;
    sin.dt_s = p.state.dt_s;
    const SafetyOutput ref = limiter.step(sin);
    ASSERT_TRUE(fit.ok);
    EXPECT_EQ(out.servo_status, st);
    EXPECT_EQ(out.safety.state, ref.state);
    EXPECT_LT((out.safety.twist_base_ee - ref.twist_base_ee).norm(), 1e-15);
    EXPECT_LT((data.servo.twist_base_ee - sd.twist_base_ee).norm(), 1e-15);
    EXPECT_NEAR(out.misorientation_rad, std::abs(misorientation_rad(fit.A)), 1e-15);
    EXPECT_GT(out.misorientation_rad, 0.2);  // the 0.3 rad roll is seen
    EXPECT_LT((out.T_base_cam - T_base_cam).norm(), 1e-15);
    p.m.tip_px.x() += 2.0;
  }
  EXPECT_GT(data.servo.twist_base_ee.norm(), 0.0);
}

TEST(ControlPeriod, NoMeasurementDeceleratesToZeroWithoutFault) {
  Period p;
  ControlData data{SafetyLimits{}};
  p.m.tip_px.x() += 40.0;  // a real error: the servo moves
  for (int k = 0; k < 50; ++k) control_period(p.model, data, p.state, p.m);
  ASSERT_GT(data.limiter.previous_command().norm(), 1e-4);
  const TipMeasurement none = TipMeasurement::none(p.model.servo.camera);
  EXPECT_TRUE(std::isinf(none.age_s));
  ControlOutput out;
  for (int k = 0; k < 200; ++k) {
    out = control_period(p.model, data, p.state, none);
    EXPECT_EQ(out.safety.state, SafetyState::kStale);
  }
  EXPECT_EQ(out.safety.fault, SafetyFault::kNone);
  EXPECT_LT(out.safety.twist_base_ee.norm(), 1e-12);  // decelerated at the limits, not cut
}

TEST(ControlPeriod, NonFiniteTipAsksForNothingAndTheCommandStaysFinite) {
  Period p;
  ControlData data{SafetyLimits{}};
  p.m.tip_px.x() += 40.0;
  for (int k = 0; k < 50; ++k) control_period(p.model, data, p.state, p.m);
  const double before = data.limiter.previous_command().norm();
  ASSERT_GT(before, 1e-4);
  p.m.tip_depth_m = std::nan("");
  const ControlOutput bad = control_period(p.model, data, p.state, p.m);
  EXPECT_EQ(bad.servo_status, ServoStatus::kNonFiniteInput);
  EXPECT_LT(data.servo.twist_base_ee.norm(), 1e-15);  // the servo requests zero
  EXPECT_TRUE(bad.safety.twist_base_ee.allFinite());
  EXPECT_LT(bad.safety.twist_base_ee.norm(), before);  // and the limiter ramps towards it
}
