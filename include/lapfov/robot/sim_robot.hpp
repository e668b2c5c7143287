#pragma once
// SimRobot: a kinematic UR5 (SPEC §9 backend `sim`) holding a 0-degree scope through a fixed
// trocar. A speedl command is executed the way a UR controller does it: every internal step the
// twist is turned into joint velocities by damped least squares at the current configuration
// and integrated, so the Cartesian twist is followed closely over a period (the RCM is held by
// the controller's twist, not by a mechanism: rcm_error_m() measures how well).
//
// \code
//   SimRobotOptions o;
//   o.q0_rad = ik.q_rad; o.T_ee_cam = T_ee_cam; o.p_base_trocar = trocar;
//   SimRobot robot(o);
//   RobotState s; robot.read_state(s);
//   robot.command_twist(twist_base_ee);     // advances the robot clock by one period
//   double e = robot.rcm_error_m();         // distance trocar <-> scope axis [m]
// \endcode
#include "lapfov/control/ur5.hpp"
#include "lapfov/robot/backend.hpp"

namespace lapfov::robot {

struct SimRobotOptions {
  control::Ur5Model ur5;              ///< kinematics and joint limits
  Vec6 q0_rad = Vec6::Zero();         ///< start configuration [rad]
  double period_s = 0.008;            ///< control period [s] (125 Hz; 0.002 for 500 Hz)
  int substeps = 4;                   ///< integration steps per period (>= 1)
  Mat4 T_ee_cam = Mat4::Identity();   ///< hand-eye: camera in the flange frame
  Vec3 p_base_trocar = Vec3::Zero();  ///< trocar point [m]
  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

class SimRobot final : public RobotBackend {
 public:
  explicit SimRobot(const SimRobotOptions& options);
  const char* name() const noexcept override { return "sim"; }
  BackendStatus read_state(RobotState& state) noexcept override;
  BackendStatus command_twist(const Vec6& twist_base_ee) noexcept override;
  void stop() noexcept override;
  bool paces_itself() const noexcept override { return false; }
  double period_s() const noexcept override { return options_.period_s; }

  /// Distance from the trocar point to the scope's optical axis (the camera z axis) [m].
  double rcm_error_m() const noexcept;
  const Vec6& q_rad() const noexcept { return q_; }
  double time_s() const noexcept { return t_; }
  Mat4 T_base_cam() const noexcept;

 private:
  SimRobotOptions options_;
  Vec6 q_;
  Vec6 qd_ = Vec6::Zero();
  double t_ = 0.0;
};

}  // namespace lapfov::robot
