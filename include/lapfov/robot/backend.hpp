#pragma once
// Robot interfaces (SPEC §2 layer `robot`, §9): one abstract backend that the deploy control
// thread talks to, with a simulated UR5 (SimRobot), the UR real-time TCP interface
// (UrScriptRobot) behind it. Everything on the control path returns a status and never throws;
// constructors and connect() do the setup and throw on bad options or unreachable robots.
//
// The cycle (ur_rtde style): read the state, compute, command, wait for the next period.
// \code
//   lapfov::robot::SimRobot robot(opts);             // or UrScriptRobot
//   lapfov::robot::RobotState s;
//   while (running) {
//     if (robot.read_state(s) != BackendStatus::kOk) break;  // UR: blocks for the next packet
//     Vec6 twist = limiter.step(...).twist_base_ee;           // safety limiter, never optional
//     robot.command_twist(twist);                             // speedl
//     if (!robot.paces_itself()) sleep_until(next_period);
//   }
//   robot.stop();
// \endcode
#include <cstdint>

#include "lapfov/core/se3.hpp"

namespace lapfov::robot {

using core::Mat4;
using core::Vec3;
using core::Vec6;

/// One robot state sample. Frames: `base` = the robot base of the UR's DH model, `ee` = the
/// flange (tool0); twists are [v; w] of the flange origin in base [m/s, rad/s] (speedl).
struct RobotState {
  double time_s = 0.0;                ///< robot clock [s] (controller time on a real robot)
  Vec6 q_rad = Vec6::Zero();          ///< actual joint angles [rad]
  Vec6 qd_radps = Vec6::Zero();       ///< actual joint velocities [rad/s]
  Mat4 T_base_ee = Mat4::Identity();  ///< flange pose
  double speed_scaling = 1.0;         ///< UR speed slider / scaling in [0, 1]; 1 in simulation
  std::int32_t robot_mode = 7;        ///< UR robot mode (7 = RUNNING); 7 in simulation
  std::int32_t safety_mode = 1;       ///< UR safety mode (1 = NORMAL); 1 in simulation
};

enum class BackendStatus : std::uint8_t {
  kOk,
  kTimeout,        ///< no state within the read timeout
  kDisconnected,   ///< socket closed or never connected
  kProtocolError,  ///< a state message failed its length/version check
  kNotRunning,     ///< robot not in RUNNING mode or safety mode not NORMAL: commands refused
  kJointLimit,     ///< simulated robot hit a joint limit and stopped there
  kNonFinite,      ///< a command with NaN/Inf was refused
};

const char* to_string(BackendStatus s) noexcept;

class RobotBackend {
 public:
  virtual ~RobotBackend() = default;
  virtual const char* name() const noexcept = 0;
  /// Latest state. A backend that paces itself (UR: the state stream is the robot's clock)
  /// blocks until the next state arrives or its timeout passes.
  virtual BackendStatus read_state(RobotState& state) noexcept = 0;
  /// Commands the flange twist [v; w] in base [m/s, rad/s] for the coming control period, as
  /// UR's speedl. Callers pass the safety limiter's output only.
  virtual BackendStatus command_twist(const Vec6& twist_base_ee) noexcept = 0;
  /// Brings the robot to rest (stopl) and ends commanding.
  virtual void stop() noexcept = 0;
  /// True when read_state() blocks on the robot's own period; false when the caller must pace.
  virtual bool paces_itself() const noexcept = 0;
  /// Nominal control period [s].
  virtual double period_s() const noexcept = 0;
};

/// How long a run waits for the arm's first state [s] (read_first_state).
inline constexpr double kFirstStateTimeoutS = 2.0;

/// The arm's first state, for a run about to start on it. A backend that has none yet
/// (kTimeout: a driver's first message still on its way, a pose publisher late on a loaded
/// machine) is asked again, a period apart, until `timeout_s` has passed; any other status is
/// returned at once (a closed socket does not come back by waiting).
BackendStatus read_first_state(RobotBackend& backend, RobotState& state,
                               double timeout_s = kFirstStateTimeoutS);

}  // namespace lapfov::robot
