// DryRobot: reports the pose it is given, its clock advances one period per accepted command,
// non-finite commands are refused, and bad construction is rejected.
#include <gtest/gtest.h>

#include <cmath>

#include "lapfov/robot/dry_robot.hpp"

using namespace lapfov;

TEST(DryRobot, ReportsTheGivenPoseAndAdvancesOnePeriodPerCommand) {
  core::Mat4 T = core::Mat4::Identity();
  T(0, 3) = 0.4;
  robot::DryRobot r(T, 0.008);
  EXPECT_STREQ(r.name(), "dry");
  EXPECT_FALSE(r.paces_itself());
  robot::RobotState s;
  ASSERT_EQ(r.read_state(s), robot::BackendStatus::kOk);
  EXPECT_EQ(s.time_s, 0.0);
  EXPECT_EQ(s.T_base_ee(0, 3), 0.4);
  for (int k = 0; k < 10; ++k)
    EXPECT_EQ(r.command_twist(core::Vec6::Constant(0.01)), robot::BackendStatus::kOk);
  core::Mat4 T2 = T;
  T2(1, 3) = -0.2;
  r.set_pose(T2);
  ASSERT_EQ(r.read_state(s), robot::BackendStatus::kOk);
  EXPECT_NEAR(s.time_s, 0.08, 1e-12);
  EXPECT_EQ(s.T_base_ee(1, 3), -0.2);
  EXPECT_EQ(r.commands(), 10);
  core::Vec6 bad = core::Vec6::Zero();
  bad(3) = std::nan("");
  EXPECT_EQ(r.command_twist(bad), robot::BackendStatus::kNonFinite);
  EXPECT_EQ(r.commands(), 10);  // refused: the clock does not move
  r.stop();
  EXPECT_TRUE(r.stopped());
}

TEST(DryRobot, RejectsABadPeriodOrPose) {
  EXPECT_THROW(robot::DryRobot(core::Mat4::Identity(), 0.0), std::invalid_argument);
  core::Mat4 T = core::Mat4::Identity();
  T(2, 3) = INFINITY;
  EXPECT_THROW(robot::DryRobot(T, 0.008), std::invalid_argument);
}
