// Proves the control tick allocation-free: malloc/calloc/realloc and operator new are interposed
// for the whole process and count calls while the guard is armed; Eigen's own run-time check
// (EIGEN_RUNTIME_NO_MALLOC) is armed too for the templates instantiated in this TU.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "lapfov/control/control_period.hpp"
#include "servo_fixture.hpp"

#include "common/malloc_guard.hpp"

using namespace lapfov::control;
using namespace lapfov::control::testing;
namespace core = lapfov::core;

LAPFOV_MALLOC_GUARD_SELF_TEST(MallocGuard)

TEST(MallocGuard, TenThousandControlPeriodsAllocateNothing) {
  for (OrientationMode mode :
       {OrientationMode::kNone, OrientationMode::kIvp, OrientationMode::kMrc}) {
    PeriodFixture p(mode, 0.002);
    const ControlModel& model = p.model;
    const ControlState& state = p.state;
    const Scene& s = p.s;
    TipMeasurement m = p.m;
    m.age_s = 0.01;
    ControlData data{SafetyLimits{}};
    double sink = 0.0;
    g_allocs = 0;
    g_armed = true;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int k = 0; k < 10000; ++k) {
      // The function deploy, servo_sim and bench_control run: affine fit, servo tick,
      // Jacobian, limiter (DLS inside), all in place.
      const ControlOutput out = control_period(model, data, state, m);
      sink += out.safety.twist_base_ee(0) + out.misorientation_rad;
      m.tip_px.x() += 1e-3;                                     // keep the inputs changing
      if (k == 5000) m = TipMeasurement::none(s.model.camera);  // and the no-measurement path
    }
    Eigen::internal::set_is_malloc_allowed(true);
    g_armed = false;
    EXPECT_EQ(g_allocs.load(), 0) << to_string(mode);
    EXPECT_TRUE(std::isfinite(sink));
  }
}
