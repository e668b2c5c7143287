#pragma once
// Safety limiter: sits between any controller and any robot backend and is never optional
// (SPEC §9). It saturates *before* sending (as ViSP's robot wrappers do) and, on anything it
// cannot trust, stops and latches a fault until reset() is called.
//
// Per step, in this order of precedence:
//  1. non-finite input (twist, q, J, RCM error, age, dt) or dt <= 0 -> zero twist, latched
//  kNonFinite
//  2. a latched fault                                               -> zero twist
//  3. |RCM error| > max_rcm_error_m                                 -> zero twist, latched
//  kRcmError
//  4. a joint outside [q_min, q_max]                                -> zero twist, latched
//  kJointLimit
//  5. measurement older than stale_after_s                          -> target twist = 0 (watchdog:
//     the output decelerates to zero at the acceleration limits; clears when data is fresh)
//  6. Cartesian speed limits: the whole twist is scaled by one factor (the direction, and with it
//     the motion about the trocar, is kept)
//  7. joint velocity limits, and no motion towards a position limit inside the margin band: again
//     one factor on the whole twist (joint velocities via damped least squares)
//  8. acceleration limits: out = prev + s (target - prev), one s in [0, 1] for all six components;
//     a blend of two RCM-preserving twists preserves the RCM (they form a linear subspace).
// The joint check of 7 is repeated on the blended output (J changes between ticks); if it has to
// scale again, joint limits win over the acceleration limit and the flag kJointScaledAfterAccel
// says so. Faults (1, 3, 4) stop at once (the robot's protective stop does the braking).
//
// Usage:
// \code
//   SafetyLimiter limiter(SafetyLimits{});   // SPEC §9 defaults
//   SafetyInput in{twist_base_ee, q, J, rcm_error_m, measurement_age_s, dt_s};
//   SafetyOutput out = limiter.step(in);
//   robot.speedl(out.twist_base_ee);
// \endcode
#include <cstdint>
#include <optional>

#include "lapfov/control/ur5.hpp"

namespace lapfov::control {

struct SafetyLimits {
  double max_linear_speed_mps = 0.05;      ///< flange linear speed [m/s] (SPEC §9)
  double max_angular_speed_radps = 0.35;   ///< angular speed [rad/s] (SPEC §9)
  double max_linear_accel_mps2 = 0.25;     ///< [m/s^2] (SPEC §9)
  double max_angular_accel_radps2 = 1.75;  ///< [rad/s^2]: same 0.2 s ramp as the linear limit
  double max_rcm_error_m = 0.003;          ///< RCM-error stop [m]
  double stale_after_s = 0.2;              ///< watchdog: measurement age that counts as stale [s]
  JointLimits joints;                      ///< position/velocity limits
  DlsOptions dls;                          ///< for the joint velocities of a twist
  /// Accept limits beyond kSafetyCeilings (`--allow-unsafe-limits`); off: validate() refuses them.
  bool allow_unsafe_limits = false;
  /// Throws std::invalid_argument on a limit that is not finite and > 0, or (unless
  /// allow_unsafe_limits) beyond its hard ceiling.
  void validate() const;
};

/// The hard ceilings of a laparoscope holder: no configuration may set SafetyLimits beyond these
/// unless it says allow_unsafe_limits (docs/deploy.md, "Hard ceilings", gives the reasons). The
/// speeds are of the flange; about a trocar 0.25 m away, 1 rad/s is the same 0.25 m/s.
struct SafetyCeilings {
  double max_linear_speed_mps = 0.25;     ///< 5x the default; a fast hand-held camera move
  double max_angular_speed_radps = 1.0;   ///< 0.25 m/s at the 0.25 m lever of a scope's shaft
  double max_linear_accel_mps2 = 1.0;     ///< 0.25 m/s -> rest in 0.25 s (31 mm)
  double max_angular_accel_radps2 = 4.0;  ///< 1 rad/s -> rest in the same 0.25 s
  double max_rcm_error_m = 0.010;         ///< a 10 mm port: beyond it the shaft levers the wall
  double stale_after_s = 1.0;             ///< watchdog: at most 1 s of motion on an old image
};
inline constexpr SafetyCeilings kSafetyCeilings{};

/// A limit beyond its ceiling: `field` is the SafetyLimits member (e.g. &SafetyLimits::
/// max_linear_speed_mps), `name` its name.
struct CeilingExcess {
  double SafetyLimits::*field = nullptr;
  const char* name = "";
  double value = 0, ceiling = 0;
};
/// The first limit of `limits` (in declaration order) beyond kSafetyCeilings, if any.
std::optional<CeilingExcess> first_ceiling_excess(const SafetyLimits& limits) noexcept;

enum class SafetyState : std::uint8_t { kOk, kLimited, kStale, kFault };
enum class SafetyFault : std::uint8_t { kNone, kNonFinite, kRcmError, kJointLimit };

/// Bit flags of the limits that acted in one step.
enum SafetyFlag : std::uint32_t {
  kSpeedScaled = 1u << 0,
  kJointVelocityScaled = 1u << 1,
  kJointPositionScaled = 1u << 2,
  kAccelLimited = 1u << 3,
  kWatchdog = 1u << 4,
  kJointScaledAfterAccel = 1u << 5,
};

struct SafetyInput {
  Vec6 twist_base_ee = Vec6::Zero();  ///< requested [v; w] of the flange, base [m/s, rad/s]
  Vec6 q_rad = Vec6::Zero();          ///< measured joint angles [rad]
  Mat6 J_base_ee = Mat6::Identity();  ///< geometric Jacobian at q_rad
  double rcm_error_m = 0.0;           ///< |e_r| [m]
  double measurement_age_s = 0.0;     ///< time since the last fresh tip measurement [s]
  double dt_s = 0.002;                ///< control period [s]
};

struct SafetyOutput {
  Vec6 twist_base_ee = Vec6::Zero();  ///< command to send
  Vec6 qd_radps = Vec6::Zero();       ///< joint velocities of that command (DLS)
  SafetyState state = SafetyState::kOk;
  SafetyFault fault = SafetyFault::kNone;
  std::uint32_t flags = 0;
};

const char* to_string(SafetyState s) noexcept;
const char* to_string(SafetyFault f) noexcept;

class SafetyLimiter {
 public:
  /// Validates `limits` (throws std::invalid_argument).
  explicit SafetyLimiter(const SafetyLimits& limits);
  SafetyOutput step(const SafetyInput& in) noexcept;
  bool faulted() const noexcept { return fault_ != SafetyFault::kNone; }
  SafetyFault fault() const noexcept { return fault_; }
  /// Clears a latched fault; the next command ramps up from zero.
  void reset() noexcept;
  /// The arm was halted outside the limiter (robot link lost, a protective stop): the next
  /// command ramps up from zero. A latched fault stays latched.
  void restart_ramp() noexcept { prev_.setZero(); }
  const SafetyLimits& limits() const noexcept { return limits_; }
  const Vec6& previous_command() const noexcept { return prev_; }

 private:
  SafetyOutput stop(SafetyFault cause) noexcept;
  /// Largest factor in [0, 1] that keeps J^+ (s * twist) inside the joint limits.
  double joint_scale(const SafetyInput& in, const Vec6& qd, std::uint32_t& flags) const noexcept;

  SafetyLimits limits_;
  Vec6 prev_ = Vec6::Zero();
  SafetyFault fault_ = SafetyFault::kNone;
};

}  // namespace lapfov::control
