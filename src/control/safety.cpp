#include "lapfov/control/safety.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "lapfov/core/enum_names.hpp"

namespace lapfov::control {

namespace {
void require_positive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string("safety limits: ") + name + " must be finite and > 0");
}
std::string shortest(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

void SafetyLimits::validate() const {
  require_positive(max_linear_speed_mps, "max_linear_speed_mps");
  require_positive(max_angular_speed_radps, "max_angular_speed_radps");
  require_positive(max_linear_accel_mps2, "max_linear_accel_mps2");
  require_positive(max_angular_accel_radps2, "max_angular_accel_radps2");
  require_positive(max_rcm_error_m, "max_rcm_error_m");
  require_positive(stale_after_s, "stale_after_s");
  joints.validate();
  dls.validate();
  if (allow_unsafe_limits) return;
  if (const auto e = first_ceiling_excess(*this))
    throw std::invalid_argument(std::string("safety limits: ") + e->name + " " +
                                shortest(e->value) + " is beyond the hard ceiling " +
                                shortest(e->ceiling) + " (allow_unsafe_limits)");
}

std::optional<CeilingExcess> first_ceiling_excess(const SafetyLimits& l) noexcept {
  const SafetyCeilings& c = kSafetyCeilings;
  const CeilingExcess all[] = {
      {&SafetyLimits::max_linear_speed_mps, "max_linear_speed_mps", l.max_linear_speed_mps,
       c.max_linear_speed_mps},
      {&SafetyLimits::max_angular_speed_radps, "max_angular_speed_radps", l.max_angular_speed_radps,
       c.max_angular_speed_radps},
      {&SafetyLimits::max_linear_accel_mps2, "max_linear_accel_mps2", l.max_linear_accel_mps2,
       c.max_linear_accel_mps2},
      {&SafetyLimits::max_angular_accel_radps2, "max_angular_accel_radps2",
       l.max_angular_accel_radps2, c.max_angular_accel_radps2},
      {&SafetyLimits::max_rcm_error_m, "max_rcm_error_m", l.max_rcm_error_m, c.max_rcm_error_m},
      {&SafetyLimits::stale_after_s, "stale_after_s", l.stale_after_s, c.stale_after_s},
  };
  for (const CeilingExcess& e : all)
    if (!(e.value <= e.ceiling)) return e;
  return std::nullopt;
}

namespace {
constexpr const char* kSafetyStateNames[] = {"ok", "limited", "stale", "fault"};
constexpr const char* kSafetyFaultNames[] = {"none", "non-finite input", "RCM error",
                                             "joint limit"};
}  // namespace

const char* to_string(SafetyState s) noexcept {
  return core::enum_name(s, kSafetyStateNames);
}

const char* to_string(SafetyFault f) noexcept {
  return core::enum_name(f, kSafetyFaultNames);
}

SafetyLimiter::SafetyLimiter(const SafetyLimits& limits) : limits_(limits) {
  limits_.validate();
}

void SafetyLimiter::reset() noexcept {
  fault_ = SafetyFault::kNone;
  prev_.setZero();
}

SafetyOutput SafetyLimiter::stop(SafetyFault cause) noexcept {
  if (fault_ == SafetyFault::kNone) fault_ = cause;
  prev_.setZero();
  SafetyOutput out;
  out.state = SafetyState::kFault;
  out.fault = fault_;
  return out;
}

double SafetyLimiter::joint_scale(const SafetyInput& in, const Vec6& qd,
                                  std::uint32_t& flags) const noexcept {
  const JointLimits& jl = limits_.joints;
  double s = 1.0;
  for (int i = 0; i < 6; ++i) {
    const double a = std::abs(qd(i));
    if (a > jl.qd_max_radps(i)) {
      s = std::min(s, jl.qd_max_radps(i) / a);
      flags |= kJointVelocityScaled;
    }
    // Room left before the soft band, in the direction of motion; one tick may not cross it.
    const double room = qd(i) > 0.0 ? (jl.q_max_rad(i) - jl.margin_rad) - in.q_rad(i)
                                    : in.q_rad(i) - (jl.q_min_rad(i) + jl.margin_rad);
    if (a > 0.0 && a * in.dt_s > room) {
      s = std::min(s, std::max(0.0, room) / (a * in.dt_s));
      flags |= kJointPositionScaled;
    }
  }
  return s;
}

SafetyOutput SafetyLimiter::step(const SafetyInput& in) noexcept {
  const bool finite = in.twist_base_ee.allFinite() && in.q_rad.allFinite() &&
                      in.J_base_ee.allFinite() && std::isfinite(in.rcm_error_m) &&
                      std::isfinite(in.measurement_age_s) && std::isfinite(in.dt_s) &&
                      in.dt_s > 0.0;
  if (!finite) return stop(SafetyFault::kNonFinite);
  if (faulted()) return stop(fault_);
  if (std::abs(in.rcm_error_m) > limits_.max_rcm_error_m) return stop(SafetyFault::kRcmError);
  if (!within_position_limits(limits_.joints, in.q_rad)) return stop(SafetyFault::kJointLimit);

  SafetyOutput out;
  Vec6 target = in.twist_base_ee;
  if (in.measurement_age_s > limits_.stale_after_s) {
    target.setZero();
    out.flags |= kWatchdog;
  }
  // 6. Cartesian speed.
  const double vn = target.head<3>().norm(), wn = target.tail<3>().norm();
  double s = 1.0;
  if (vn > limits_.max_linear_speed_mps) s = std::min(s, limits_.max_linear_speed_mps / vn);
  if (wn > limits_.max_angular_speed_radps) s = std::min(s, limits_.max_angular_speed_radps / wn);
  if (s < 1.0) {
    target *= s;
    out.flags |= kSpeedScaled;
  }
  // 7. Joints.
  const Mat6 J_inv = dls_inverse(in.J_base_ee, limits_.dls);
  if (!J_inv.allFinite()) return stop(SafetyFault::kNonFinite);
  Vec6 qd = J_inv * target;
  const double sj = joint_scale(in, qd, out.flags);
  if (sj < 1.0) target *= sj;
  // 8. Acceleration.
  const Vec6 delta = target - prev_;
  const double dv = delta.head<3>().norm(), dw = delta.tail<3>().norm();
  double sa = 1.0;
  const double dv_max = limits_.max_linear_accel_mps2 * in.dt_s;
  const double dw_max = limits_.max_angular_accel_radps2 * in.dt_s;
  if (dv > dv_max) sa = std::min(sa, dv_max / dv);
  if (dw > dw_max) sa = std::min(sa, dw_max / dw);
  Vec6 cmd = target;
  if (sa < 1.0) {
    cmd = prev_ + sa * delta;
    out.flags |= kAccelLimited;
    // prev_ was checked against last tick's J: check the blend against this tick's.
    qd = J_inv * cmd;
    std::uint32_t f2 = 0;
    const double s2 = joint_scale(in, qd, f2);
    if (s2 < 1.0) {
      cmd *= s2;
      out.flags |= kJointScaledAfterAccel | f2;
    }
    // Keep the Cartesian limits exact against rounding in the blend.
    const double cv = cmd.head<3>().norm(), cw = cmd.tail<3>().norm();
    double sc = 1.0;
    if (cv > limits_.max_linear_speed_mps) sc = std::min(sc, limits_.max_linear_speed_mps / cv);
    if (cw > limits_.max_angular_speed_radps)
      sc = std::min(sc, limits_.max_angular_speed_radps / cw);
    cmd *= sc;
  }
  out.twist_base_ee = cmd;
  out.qd_radps = J_inv * cmd;
  prev_ = cmd;
  out.state = (out.flags & kWatchdog) ? SafetyState::kStale
              : out.flags             ? SafetyState::kLimited
                                      : SafetyState::kOk;
  return out;
}

}  // namespace lapfov::control
