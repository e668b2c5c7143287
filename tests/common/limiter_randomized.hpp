#pragma once
// The safety limiter's randomized check, shared by tests/control/test_safety.cpp (10^5 ticks
// in ctest) and the limiter_randomized executable (scripts/limiter_randomized.sh, 10^6 ticks):
// a consistent arm (q integrates the output, J = J(q)) fed random requests from 0.01x to 100x the
// limits, with NaN, Inf and huge values injected into every field, and random fault resets.
// Checked on every tick: a finite output, the Cartesian speed limits, the joint velocity limits,
// zero output while faulted, and the acceleration limits except on the tick a fault stops the arm
// or where the joint limits had to rescale a blended command (counted as accel-exempt).
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "lapfov/control/safety.hpp"

namespace lapfov::testing {

struct LimiterCheck {
  long ticks = 0, faults = 0, watchdog = 0, accel_exempt = 0;
  long violations = 0;          ///< ticks whose command broke a limit
  std::string first_violation;  ///< what the first one broke, and where
};

inline LimiterCheck check_limiter_randomized(long episodes, int ticks_per_episode,
                                             unsigned seed = 2021) {
  using namespace lapfov::control;
  const SafetyLimits L;
  const Ur5Model ur5;
  const Vec6 q_home(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> field(0, 6);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const double specials[] = {nan, inf, -inf, 1e300, -1e300, 0.0};
  LimiterCheck c;
  auto violate = [&](bool bad, const char* what, long episode, int k) {
    if (!bad) return;
    if (c.violations++ == 0) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s (episode %ld, tick %d)", what, episode, k);
      c.first_violation = buf;
    }
  };
  for (long episode = 0; episode < episodes; ++episode) {
    SafetyLimiter lim{L};
    Vec6 q = q_home;
    for (int i = 0; i < 6; ++i) q(i) += 0.5 * u(rng);
    Vec6 prev = Vec6::Zero();
    for (int k = 0; k < ticks_per_episode; ++k, ++c.ticks) {
      SafetyInput in;
      const double scale = std::pow(10.0, 2.0 * u(rng));  // 0.01x .. 100x the limits
      for (int i = 0; i < 3; ++i) in.twist_base_ee(i) = 0.05 * scale * u(rng);
      for (int i = 3; i < 6; ++i) in.twist_base_ee(i) = 0.35 * scale * u(rng);
      in.q_rad = q;
      in.J_base_ee = ur5_jacobian(ur5, q);
      in.rcm_error_m = 0.002 * std::abs(u(rng));
      in.measurement_age_s = u(rng) > 0.9 ? 0.5 : 0.0;
      in.dt_s = u(rng) > 0.0 ? 0.002 : 0.008;
      if (u(rng) > 0.98) {  // inject a special value into one field
        const double v = specials[std::uniform_int_distribution<int>(0, 5)(rng)];
        switch (field(rng)) {
          case 0:
            in.twist_base_ee(std::abs(int(6 * u(rng))) % 6) = v;
            break;
          case 1:
            in.q_rad(std::abs(int(6 * u(rng))) % 6) = v;
            break;
          case 2:
            in.J_base_ee(1, 4) = v;
            break;
          case 3:
            in.rcm_error_m = v;
            break;
          case 4:
            in.measurement_age_s = v;
            break;
          case 5:
            in.dt_s = v;
            break;
          default:
            in.twist_base_ee.setConstant(v);
            break;
        }
      }
      const bool was_faulted = lim.faulted();
      const SafetyOutput out = lim.step(in);
      const Vec6& cmd = out.twist_base_ee;
      violate(!cmd.allFinite(), "non-finite command", episode, k);
      violate(!(cmd.head<3>().norm() <= L.max_linear_speed_mps * (1 + 1e-12)), "linear speed",
              episode, k);
      violate(!(cmd.tail<3>().norm() <= L.max_angular_speed_radps * (1 + 1e-12)), "angular speed",
              episode, k);
      if (out.state == SafetyState::kFault) {
        ++c.faults;
        violate(cmd.norm() != 0.0, "motion while faulted", episode, k);
        violate(!lim.faulted(), "fault state without a latched fault", episode, k);
      } else {
        violate(was_faulted, "a latched fault cleared itself", episode, k);
        for (int i = 0; i < 6; ++i)
          violate(!(std::abs(out.qd_radps(i)) <= L.joints.qd_max_radps(i) * (1 + 1e-9)),
                  "joint velocity", episode, k);
        if (out.flags & kWatchdog) ++c.watchdog;
        if (out.flags & kJointScaledAfterAccel) {
          ++c.accel_exempt;
        } else {
          violate(!((cmd - prev).head<3>().norm() <=
                    L.max_linear_accel_mps2 * in.dt_s * (1 + 1e-9) + 1e-15),
                  "linear acceleration", episode, k);
          violate(!((cmd - prev).tail<3>().norm() <=
                    L.max_angular_accel_radps2 * in.dt_s * (1 + 1e-9) + 1e-15),
                  "angular acceleration", episode, k);
        }
        q += out.qd_radps * in.dt_s;
      }
      prev = cmd;
      if (lim.faulted() && u(rng) > 0.95) {
        lim.reset();
        prev.setZero();
      }
    }
  }
  return c;
}

}  // namespace lapfov::testing
