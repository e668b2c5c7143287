#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "common/limiter_randomized.hpp"
#include "lapfov/control/safety.hpp"

using namespace lapfov::control;

namespace {
const Vec6 kQHome(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);

SafetyInput input_at(const Vec6& q, const Vec6& twist, double dt = 0.002) {
  SafetyInput in;
  in.q_rad = q;
  in.J_base_ee = ur5_jacobian(Ur5Model{}, q);
  in.twist_base_ee = twist;
  in.dt_s = dt;
  return in;
}
}  // namespace

TEST(Safety, DefaultsAreTheSpec) {
  const SafetyLimits l;
  EXPECT_DOUBLE_EQ(l.max_linear_speed_mps, 0.05);
  EXPECT_DOUBLE_EQ(l.max_angular_speed_radps, 0.35);
  EXPECT_DOUBLE_EQ(l.max_linear_accel_mps2, 0.25);
  SafetyLimits bad;
  bad.max_linear_speed_mps = 0;
  EXPECT_THROW(SafetyLimiter{bad}, std::invalid_argument);
}

TEST(Safety, LimitsBeyondTheHardCeilingsAreRefusedUnlessAllowed) {
  const SafetyLimits defaults;
  EXPECT_FALSE(first_ceiling_excess(defaults).has_value());
  // Each limit just past its ceiling is the one named; at the ceiling it is accepted.
  const std::pair<double SafetyLimits::*, double> cases[] = {
      {&SafetyLimits::max_linear_speed_mps, kSafetyCeilings.max_linear_speed_mps},
      {&SafetyLimits::max_angular_speed_radps, kSafetyCeilings.max_angular_speed_radps},
      {&SafetyLimits::max_linear_accel_mps2, kSafetyCeilings.max_linear_accel_mps2},
      {&SafetyLimits::max_angular_accel_radps2, kSafetyCeilings.max_angular_accel_radps2},
      {&SafetyLimits::max_rcm_error_m, kSafetyCeilings.max_rcm_error_m},
      {&SafetyLimits::stale_after_s, kSafetyCeilings.stale_after_s}};
  for (const auto& [field, ceiling] : cases) {
    SafetyLimits l;
    l.*field = ceiling;
    EXPECT_NO_THROW(l.validate());
    l.*field = ceiling * 1.01;
    const auto e = first_ceiling_excess(l);
    ASSERT_TRUE(e.has_value());
    EXPECT_EQ(e->field, field);
    EXPECT_EQ(e->value, ceiling * 1.01);
    EXPECT_EQ(e->ceiling, ceiling);
    try {
      l.validate();
      ADD_FAILURE() << e->name << " accepted beyond its ceiling";
    } catch (const std::invalid_argument& err) {
      EXPECT_NE(std::string(err.what()).find(e->name), std::string::npos) << err.what();
    }
    EXPECT_THROW(SafetyLimiter{l}, std::invalid_argument);
    l.allow_unsafe_limits = true;
    EXPECT_NO_THROW(SafetyLimiter{l});
    l.*field = 0.0;  // the override never admits a non-positive limit
    EXPECT_THROW(l.validate(), std::invalid_argument);
  }
}

TEST(Safety, SpeedIsScaledKeepingTheDirectionAndRampedAtTheAccelerationLimit) {
  SafetyLimiter lim{SafetyLimits{}};
  Vec6 twist;
  twist << 0.3, -0.4, 0.0, 0.0, 0.0, 1.0;  // far beyond both limits
  SafetyOutput out;
  int ticks = 0;
  do {
    out = lim.step(input_at(kQHome, twist));
    ++ticks;
    EXPECT_LE(out.twist_base_ee.head<3>().norm(), 0.05 + 1e-12);
    EXPECT_LE(out.twist_base_ee.tail<3>().norm(), 0.35 + 1e-12);
  } while ((out.flags & kAccelLimited) && ticks < 10000);
  // Direction kept: parallel to the request.
  EXPECT_LT((out.twist_base_ee.normalized() - twist.normalized()).norm(), 1e-9);
  // Binding limit: |w| = 0.35 gives |v| = 0.175 > 0.05, so the speed limit on v binds.
  EXPECT_NEAR(out.twist_base_ee.head<3>().norm(), 0.05, 1e-12);
  // 0.05 m/s at 0.25 m/s^2 from rest: 0.2 s = 100 ticks at 500 Hz.
  EXPECT_NEAR(ticks, 101, 1);
}

TEST(Safety, WatchdogDeceleratesToZeroAndRecovers) {
  SafetyLimiter lim{SafetyLimits{}};
  Vec6 twist = Vec6::Zero();
  twist(0) = 0.04;
  for (int k = 0; k < 200; ++k) lim.step(input_at(kQHome, twist));
  SafetyInput in = input_at(kQHome, twist);
  in.measurement_age_s = 1.0;
  double prev = 0.04;
  int k = 0;
  for (; k < 1000; ++k) {
    const SafetyOutput out = lim.step(in);
    EXPECT_EQ(out.state, SafetyState::kStale);
    const double v = out.twist_base_ee.head<3>().norm();
    EXPECT_LE(prev - v, 0.25 * 0.002 + 1e-12);
    prev = v;
    if (v == 0.0) break;
  }
  EXPECT_EQ(prev, 0.0);
  EXPECT_NEAR(k, 80, 1);  // 0.04 / 0.25 = 0.16 s
  EXPECT_FALSE(lim.faulted());
  in.measurement_age_s = 0.0;
  EXPECT_GT(lim.step(in).twist_base_ee.norm(), 0.0);
}

TEST(Safety, NonFiniteInputStopsAndLatchesUntilReset) {
  SafetyLimiter lim{SafetyLimits{}};
  Vec6 twist = Vec6::Zero();
  twist(1) = 0.01;
  lim.step(input_at(kQHome, twist));
  SafetyInput bad = input_at(kQHome, twist);
  bad.J_base_ee(2, 3) = std::numeric_limits<double>::infinity();
  SafetyOutput out = lim.step(bad);
  EXPECT_EQ(out.state, SafetyState::kFault);
  EXPECT_EQ(out.fault, SafetyFault::kNonFinite);
  EXPECT_EQ(out.twist_base_ee.norm(), 0.0);
  out = lim.step(input_at(kQHome, twist));  // good input again: still latched
  EXPECT_EQ(out.state, SafetyState::kFault);
  EXPECT_EQ(out.twist_base_ee.norm(), 0.0);
  lim.reset();
  out = lim.step(input_at(kQHome, twist));
  EXPECT_NE(out.state, SafetyState::kFault);
  EXPECT_GT(out.twist_base_ee.norm(), 0.0);
}

TEST(Safety, RcmErrorStop) {
  SafetyLimiter lim{SafetyLimits{}};
  SafetyInput in = input_at(kQHome, Vec6::Constant(0.01));
  in.rcm_error_m = 0.0031;
  EXPECT_EQ(lim.step(in).fault, SafetyFault::kRcmError);
  in.rcm_error_m = 0.0;
  EXPECT_EQ(lim.step(in).twist_base_ee.norm(), 0.0);
}

TEST(Safety, JointLimitBandBlocksMotionTowardsTheLimitOnly) {
  SafetyLimits l;
  l.joints.q_max_rad(0) = 0.1;  // joint 0 at 0.1 - margin/2: inside the band
  SafetyLimiter lim{l};
  Vec6 q = kQHome;
  q(0) = 0.1 - 0.5 * l.joints.margin_rad;
  // A twist that is pure joint-0 motion: J.col(0).
  const Mat6 J = ur5_jacobian(Ur5Model{}, q);
  const Vec6 towards = 0.05 * J.col(0) / J.col(0).head<3>().norm();
  SafetyInput in = input_at(q, towards);
  SafetyOutput out = lim.step(in);
  EXPECT_TRUE(out.flags & kJointPositionScaled);
  EXPECT_LT(out.qd_radps(0), 1e-9);
  in.twist_base_ee = -towards;
  for (int k = 0; k < 5; ++k) out = lim.step(in);
  EXPECT_LT(out.qd_radps(0), -1e-6);  // moving away is allowed
  q(0) = 0.2;                         // beyond the hard limit: latched stop
  EXPECT_EQ(lim.step(input_at(q, towards)).fault, SafetyFault::kJointLimit);
}

TEST(Safety, RandomizedInputsNeverProduceACommandBeyondTheLimits) {
  // tests/common/limiter_randomized.hpp: 200 episodes of 500 ticks here, 10^6 ticks in
  // scripts/limiter_randomized.sh.
  const lapfov::testing::LimiterCheck c = lapfov::testing::check_limiter_randomized(200, 500);
  RecordProperty("ticks", std::to_string(c.ticks));
  RecordProperty("fault_ticks", std::to_string(c.faults));
  RecordProperty("accel_exempt_ticks", std::to_string(c.accel_exempt));
  std::printf("randomized: %ld ticks, %ld fault ticks, %ld watchdog, %ld accel-exempt\n", c.ticks,
              c.faults, c.watchdog, c.accel_exempt);
  EXPECT_EQ(c.ticks, 100000);
  EXPECT_EQ(c.violations, 0) << c.first_violation;
  EXPECT_GT(c.faults, 0);
  EXPECT_GT(c.watchdog, 0);
}
