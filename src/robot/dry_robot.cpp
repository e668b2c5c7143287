#include "lapfov/robot/dry_robot.hpp"

#include <stdexcept>
#include <string>

namespace lapfov::robot {

DryRobot::DryRobot(const Mat4& T_base_ee, double period_s) : T_(T_base_ee), period_(period_s) {
  if (!(period_s > 0.0))
    throw std::invalid_argument("DryRobot: period_s must be > 0, got " + std::to_string(period_s));
  if (!T_base_ee.allFinite()) throw std::invalid_argument("DryRobot: non-finite start pose");
}

BackendStatus DryRobot::read_state(RobotState& s) noexcept {
  s.time_s = t_;
  s.T_base_ee = T_;
  return BackendStatus::kOk;
}

BackendStatus DryRobot::command_twist(const Vec6& twist) noexcept {
  if (!twist.allFinite()) return BackendStatus::kNonFinite;
  t_ += period_;
  ++commands_;
  return BackendStatus::kOk;
}

}  // namespace lapfov::robot
