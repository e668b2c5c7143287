#include "lapfov/robot/sim_robot.hpp"

#include <stdexcept>

namespace lapfov::robot {

void SimRobotOptions::validate() const {
  ur5.validate();
  if (!(period_s > 0.0 && period_s <= 0.1))
    throw std::invalid_argument("SimRobotOptions.period_s must be in (0, 0.1] s");
  if (substeps < 1) throw std::invalid_argument("SimRobotOptions.substeps must be >= 1");
  if (!q0_rad.allFinite()) throw std::invalid_argument("SimRobotOptions.q0_rad is not finite");
  if (!control::within_position_limits(ur5.limits, q0_rad))
    throw std::invalid_argument("SimRobotOptions.q0_rad outside the joint limits");
  if (!core::is_rigid(T_ee_cam)) throw std::invalid_argument("SimRobotOptions.T_ee_cam not rigid");
  if (!p_base_trocar.allFinite())
    throw std::invalid_argument("SimRobotOptions.p_base_trocar is not finite");
}

SimRobot::SimRobot(const SimRobotOptions& options) : options_(options), q_(options.q0_rad) {
  options_.validate();
}

BackendStatus SimRobot::read_state(RobotState& s) noexcept {
  s.time_s = t_;
  s.q_rad = q_;
  s.qd_radps = qd_;
  s.T_base_ee = control::ur5_forward(options_.ur5, q_);
  s.speed_scaling = 1.0;
  s.robot_mode = 7;
  s.safety_mode = 1;
  return BackendStatus::kOk;
}

BackendStatus SimRobot::command_twist(const Vec6& twist) noexcept {
  const double h = options_.period_s / options_.substeps;
  if (!twist.allFinite()) {
    qd_.setZero();
    t_ += options_.period_s;
    return BackendStatus::kNonFinite;
  }
  BackendStatus st = BackendStatus::kOk;
  Vec6 qd_mean = Vec6::Zero();
  for (int i = 0; i < options_.substeps; ++i) {
    // speedl as the controller executes it: the Cartesian twist is re-resolved at every internal
    // step, so the flange follows the twist and not a frozen joint velocity.
    const control::Mat6 J = control::ur5_jacobian(options_.ur5, q_);
    Vec6 qd = control::dls_joint_velocity(J, twist, options_.ur5.dls);
    qd = qd.cwiseMax(-options_.ur5.limits.qd_max_radps).cwiseMin(options_.ur5.limits.qd_max_radps);
    Vec6 q_next = q_ + h * qd;
    const auto& lim = options_.ur5.limits;
    if (!control::within_position_limits(lim, q_next)) {
      // A real arm protective-stops at its limits: hold the joint there.
      q_next = q_next.cwiseMax(lim.q_min_rad).cwiseMin(lim.q_max_rad);
      st = BackendStatus::kJointLimit;
    }
    qd_mean += (q_next - q_) / options_.period_s;
    q_ = q_next;
  }
  qd_ = qd_mean;
  t_ += options_.period_s;
  return st;
}

void SimRobot::stop() noexcept {
  qd_.setZero();
}

Mat4 SimRobot::T_base_cam() const noexcept {
  return control::ur5_forward(options_.ur5, q_) * options_.T_ee_cam;
}

double SimRobot::rcm_error_m() const noexcept {
  const Mat4 T = T_base_cam();
  const Vec3 d = options_.p_base_trocar - T.topRightCorner<3, 1>();
  const Vec3 z = T.block<3, 1>(0, 2);
  return (d - d.dot(z) * z).norm();
}

}  // namespace lapfov::robot
