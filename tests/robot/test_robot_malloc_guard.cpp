// The robot side of deploy's control tick allocates nothing: SimRobot read_state/command_twist and
// the latest-value buffers, under the same process-wide malloc/new interposition as
// tests/control/test_malloc_guard.cpp (the servo tick and limiter are proven there).
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "lapfov/control/ur5.hpp"
#include "lapfov/robot/latest_value.hpp"
#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/robot/udp_bridge.hpp"

#include "common/malloc_guard.hpp"

using namespace lapfov;
using core::Mat4;
using core::Vec6;

namespace {
struct Meas {
  double t = 0;
  Eigen::Vector2d px = Eigen::Vector2d::Zero();
  Mat4 T = Mat4::Identity();
};
}  // namespace

LAPFOV_MALLOC_GUARD_SELF_TEST(RobotMallocGuard)

TEST(RobotMallocGuard, SimRobotAndBuffersAllocateNothingOver10000Ticks) {
  robot::SimRobotOptions o;
  o.q0_rad = Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
  robot::SimRobot r(o);
  robot::LatestValue<Meas> buf;
  robot::RobotState st;
  Vec6 twist;
  twist << 0.002, -0.001, 0.001, 0.01, -0.02, 0.03;
  Meas m, out;
  double sink = 0;
  g_allocs = 0;
  g_armed = true;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 10000; ++k) {
    r.read_state(st);
    m.t = st.time_s;
    m.T = st.T_base_ee;
    buf.write(m);
    if (buf.read(out)) sink += out.t;
    r.command_twist((k % 2 ? 1.0 : -1.0) * twist);
    sink += r.rcm_error_m();
    const auto bytes = robot::encode_tip_packet(robot::TipPacket{});
    robot::TipPacket p;
    sink += robot::decode_tip_packet(bytes.data(), bytes.size(), p) == robot::PacketStatus::kOk;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_TRUE(std::isfinite(sink));
}
