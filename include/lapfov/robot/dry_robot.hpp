#pragma once
// The backend of runs that drive no robot (SPEC §9: recorded sources never drive a robot; the
// `udp` link hands the control to a ROS-side controller). It reports the pose it is given (the
// frame's logged pose, or the start pose), advances its clock one period per command and
// discards the commands, so the whole control period still runs and is logged.
#include "lapfov/robot/backend.hpp"

namespace lapfov::robot {

class DryRobot final : public RobotBackend {
 public:
  /// `T_base_ee`: the pose reported until set_pose(); `period_s` > 0.
  DryRobot(const Mat4& T_base_ee, double period_s);
  const char* name() const noexcept override { return "dry"; }
  BackendStatus read_state(RobotState& state) noexcept override;
  BackendStatus command_twist(const Vec6& twist_base_ee) noexcept override;
  void stop() noexcept override { stopped_ = true; }
  bool paces_itself() const noexcept override { return false; }
  double period_s() const noexcept override { return period_; }
  /// The pose the next read_state() reports (a recording's logged pose of the latest frame).
  void set_pose(const Mat4& T_base_ee) noexcept { T_ = T_base_ee; }
  long commands() const noexcept { return commands_; }
  bool stopped() const noexcept { return stopped_; }

 private:
  Mat4 T_;
  double t_ = 0.0, period_;
  long commands_ = 0;
  bool stopped_ = false;
};

}  // namespace lapfov::robot
