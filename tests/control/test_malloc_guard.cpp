// Proves the control tick allocation-free: malloc/calloc/realloc and operator new are interposed
// for the whole process and count calls while the guard is armed; Eigen's own run-time check
// (EIGEN_RUNTIME_NO_MALLOC) is armed too for the templates instantiated in this TU.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "lapfov/control/safety.hpp"
#include "servo_fixture.hpp"

#include "common/malloc_guard.hpp"

using namespace lapfov::control;
using namespace lapfov::control::testing;
namespace core = lapfov::core;

LAPFOV_MALLOC_GUARD_SELF_TEST(MallocGuard)

TEST(MallocGuard, TenThousandTicksAllocateNothing) {
  for (OrientationMode mode :
       {OrientationMode::kNone, OrientationMode::kIvp, OrientationMode::kMrc}) {
    Scene s = make_scene(0.3, -0.2, 0.13);
    s.model.orientation = mode;
    const Ur5Model ur5;
    SafetyLimiter limiter{SafetyLimits{}};
    ServoData d;
    Mat4 T_base_ee = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
    ServoInput in = measure(s, T_base_ee);
    Vec6 q(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
    SafetyInput sin;
    sin.dt_s = 0.002;
    double sink = 0.0;
    g_allocs = 0;
    g_armed = true;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int k = 0; k < 10000; ++k) {
      // The control period: servo tick, Jacobian, limiter (DLS inside), all in place.
      servo_tick(s.model, d, in);
      sin.twist_base_ee = d.twist_base_ee;
      sin.q_rad = q;
      sin.J_base_ee = ur5_jacobian(ur5, q);
      sin.rcm_error_m = d.e_r_m.norm();
      const SafetyOutput out = limiter.step(sin);
      sink += out.twist_base_ee(0);
      in.tip_px.x() += 1e-3;  // keep the inputs changing
    }
    Eigen::internal::set_is_malloc_allowed(true);
    g_armed = false;
    EXPECT_EQ(g_allocs.load(), 0) << to_string(mode);
    EXPECT_TRUE(std::isfinite(sink));
  }
}
