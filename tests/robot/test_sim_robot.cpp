#include <gtest/gtest.h>

#include <cmath>

#include "lapfov/control/orientation.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/control/ur5.hpp"
#include "lapfov/core/rcm.hpp"
#include "lapfov/robot/sim_robot.hpp"

using namespace lapfov;
using core::Mat3;
using core::Mat4;
using core::Vec3;
using core::Vec6;

namespace {
constexpr double kPi = 3.14159265358979323846;

struct TrocarSetup {
  robot::SimRobotOptions opt;
  control::ServoModel model;
  Mat4 T_base_cam0;
};

// Trocar, oblique 0-degree scope and UR5 start configuration as in servo_sim.
TrocarSetup make_setup(double period_s) {
  TrocarSetup s;
  s.model.camera = core::PinholeCamera::from_hfov(640, 480, 70.0 * kPi / 180.0);
  s.model.p_base_trocar = Vec3(0.40, 0.0, 0.16);
  s.model.T_ee_cam = core::make_transform(Mat3::Identity(), Vec3(0.0, 0.0, 0.30));
  const double tilt = 25.0 * kPi / 180.0;
  s.T_base_cam0 = core::camera_through_trocar(
      s.model.p_base_trocar, Vec3(std::sin(tilt), 0, -std::cos(tilt)), 0.05, Vec3(0, -1, 0));
  s.model.T_base_nls = s.T_base_cam0;
  s.model.validate();
  const control::Ur5Model ur5;
  const auto ik = control::ur5_inverse_numeric(ur5, s.T_base_cam0 * core::inverse(s.model.T_ee_cam),
                                               Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0), 500);
  EXPECT_TRUE(ik.converged);
  s.opt.q0_rad = ik.q_rad;
  s.opt.period_s = period_s;
  s.opt.T_ee_cam = s.model.T_ee_cam;
  s.opt.p_base_trocar = s.model.p_base_trocar;
  return s;
}
}  // namespace

TEST(SimRobot, StartsOnTheTrocarAndReportsItsState) {
  const TrocarSetup s = make_setup(0.008);
  robot::SimRobot r(s.opt);
  robot::RobotState st;
  ASSERT_EQ(r.read_state(st), robot::BackendStatus::kOk);
  EXPECT_EQ(st.time_s, 0.0);
  EXPECT_LT((st.T_base_ee * s.model.T_ee_cam - s.T_base_cam0).norm(), 1e-8);
  EXPECT_LT(r.rcm_error_m(), 1e-8);
  EXPECT_FALSE(r.paces_itself());
}

TEST(SimRobot, FollowsTheCommandedCartesianTwist) {
  const TrocarSetup s = make_setup(0.008);
  robot::SimRobot r(s.opt);
  robot::RobotState a, b;
  r.read_state(a);
  Vec6 v;
  v << 0.01, -0.005, 0.008, 0.05, -0.1, 0.2;
  for (int k = 0; k < 125; ++k) r.command_twist(v);  // 1 s
  r.read_state(b);
  EXPECT_NEAR(b.time_s, 1.0, 1e-9);
  // Translation of the flange origin: v * 1 s.
  const Vec3 dp = b.T_base_ee.topRightCorner<3, 1>() - a.T_base_ee.topRightCorner<3, 1>();
  EXPECT_LT((dp - v.head<3>()).norm(), 2e-4) << dp.transpose();
  // Rotation: exp(w * 1 s) R_a.
  const Mat3 R_expected = core::exp_so3(v.tail<3>()) * a.T_base_ee.topLeftCorner<3, 3>();
  EXPECT_LT(core::rotation_angle(R_expected.transpose() * b.T_base_ee.topLeftCorner<3, 3>()), 2e-3);
}

TEST(SimRobot, KeepsTheRcmUnderTheNullSpaceServoAt125And500Hz) {
  for (double period : {0.008, 0.002}) {
    const TrocarSetup s = make_setup(period);
    robot::SimRobot r(s.opt);
    // A tool tip off-centre and too far: the servo pivots, rolls and inserts.
    const Vec3 p_tip = core::transform_point(s.T_base_cam0, Vec3(0.03, -0.02, 0.13));
    const auto ref = control::reference_grid(Vec3::Zero(), Vec3::UnitZ(), s.T_base_cam0, 5, 0.02);
    control::ServoData data;
    double max_rcm = 0;
    robot::RobotState st;
    const int n = static_cast<int>(std::lround(10.0 / period));
    for (int k = 0; k < n; ++k) {
      r.read_state(st);
      const Mat4 T_base_cam = st.T_base_ee * s.model.T_ee_cam;
      const Vec3 p = core::transform_point(core::inverse(T_base_cam), p_tip);
      control::ServoInput in;
      in.T_base_ee = st.T_base_ee;
      in.tip_px = *s.model.camera.project(p);
      in.tip_depth_m = p.z();
      in.target_px = Eigen::Vector2d(s.model.camera.cx, s.model.camera.cy);
      in.target_depth_m = 0.10;
      const auto fit = control::affine_between_views(T_base_cam, s.model.T_base_nls, ref);
      in.A_cam_to_nls = fit.A;
      in.affine_valid = fit.ok;
      ASSERT_NE(control::servo_tick(s.model, data, in), control::ServoStatus::kNonFiniteInput);
      ASSERT_EQ(r.command_twist(data.twist_base_ee), robot::BackendStatus::kOk);
      max_rcm = std::max(max_rcm, r.rcm_error_m());
    }
    const Mat4 T_base_cam = r.T_base_cam();
    const Vec3 p = core::transform_point(core::inverse(T_base_cam), p_tip);
    const Eigen::Vector2d px = *s.model.camera.project(p);
    RecordProperty("max_rcm_error_m_" + std::to_string(static_cast<int>(1 / period)),
                   std::to_string(max_rcm));
    EXPECT_LT(max_rcm, 0.5e-3) << period;
    EXPECT_LT((px - Eigen::Vector2d(320, 240)).norm(), 1.0) << period;
  }
}

TEST(SimRobot, StopsAtJointLimitsAndRefusesNonFiniteCommands) {
  TrocarSetup s = make_setup(0.008);
  s.opt.ur5.limits.q_max_rad(5) = s.opt.q0_rad(5) + 0.01;
  robot::SimRobot r(s.opt);
  Vec6 w = Vec6::Zero();
  robot::RobotState st;
  r.read_state(st);
  // Spin about the flange axis: joint 6 runs into its (lowered) limit.
  w.tail<3>() = st.T_base_ee.block<3, 1>(0, 2) * 0.3;
  robot::BackendStatus last = robot::BackendStatus::kOk;
  for (int k = 0; k < 50; ++k) last = r.command_twist(w);
  EXPECT_EQ(last, robot::BackendStatus::kJointLimit);
  EXPECT_LE(r.q_rad()(5), s.opt.ur5.limits.q_max_rad(5) + 1e-12);
  Vec6 nan = Vec6::Zero();
  nan(0) = std::nan("");
  const Vec6 q_before = r.q_rad();
  EXPECT_EQ(r.command_twist(nan), robot::BackendStatus::kNonFinite);
  EXPECT_EQ(r.q_rad(), q_before);
  s.opt.substeps = 0;
  EXPECT_THROW(robot::SimRobot{s.opt}, std::invalid_argument);
}
