#include "lapfov/runtime/run_log.hpp"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "lapfov/control/safety.hpp"

namespace lapfov::runtime {

namespace {
void add_matrix_values(std::vector<double>& row, const core::Mat4& T) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) row.push_back(T(r, c));
}
}  // namespace

void record_control_period(const control::ControlModel& model, const control::ControlOutput& out,
                           const control::ControlData& data, const control::TipMeasurement& m,
                           double t_s, const core::Vec6& q_rad, const core::Mat4& T_base_ee,
                           const core::Vec3& true_tool_base, TickRecord& r) noexcept {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  r.t = t_s;
  r.T_base_ee = T_base_ee;
  r.T_base_cam = out.T_base_cam;
  // No measurement this tick (TipMeasurement::none's placeholder tip and depth: none yet, one
  // flagged invalid, or the stop ramp): no measured value, so that no error, depth or
  // convergence is reported from it.
  const bool measured = std::isfinite(m.age_s);
  r.meas_px = measured ? m.tip_px : Vec2(NAN, NAN);
  r.meas_depth = measured ? m.tip_depth_m : NAN;
  r.age = measured ? m.age_s : 1e9;
  r.target_px = m.target_px;
  r.target_depth = m.target_depth_m;
  r.cmd = out.safety.twist_base_ee;
  r.req = data.servo.twist_base_ee;
  r.theta_deg = data.servo.theta_star_rad / kDeg;
  r.rcm = data.servo.e_r_m.norm();
  r.V = data.servo.lyapunov_V;
  r.servo_status = static_cast<int>(out.servo_status);
  r.safety_state = static_cast<int>(out.safety.state);
  r.flags = out.safety.flags;
  r.q = q_rad;
  r.mis_deg = out.misorientation_rad / kDeg;
  r.tip_base = true_tool_base;
  if (true_tool_base.allFinite()) {
    const core::Vec3 p = core::transform_point(core::inverse(out.T_base_cam), true_tool_base);
    const auto px = p.z() > 0 ? model.servo.camera.project(p) : std::nullopt;
    r.true_px = px ? *px : Vec2(NAN, NAN);
    r.true_depth = p.z();
    r.err_px = r.true_px - r.target_px;
    r.depth_err = r.true_depth - r.target_depth;
  } else {
    r.true_px = Vec2(NAN, NAN);
    r.true_depth = NAN;
    r.err_px = r.meas_px - r.target_px;
    r.depth_err = r.meas_depth - r.target_depth;
  }
}

void add_matrix_columns(std::vector<std::string>& cols, const std::string& name) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) cols.push_back(name + "_" + std::to_string(r) + std::to_string(c));
}

std::vector<std::string> tick_log_columns(bool extended) {
  std::vector<std::string> cols{"time"};
  add_matrix_columns(cols, "T_base_ee");
  add_matrix_columns(cols, "T_base_cam");
  for (const char* c : {"tip_base_x",
                        "tip_base_y",
                        "tip_base_z",
                        "measured_tip_u",
                        "measured_tip_v",
                        "measured_tip_depth_m",
                        "measurement_age_s",
                        "true_tip_u",
                        "true_tip_v",
                        "true_tip_depth_m",
                        "target_tip_u",
                        "target_tip_v",
                        "target_depth_m",
                        "cmd_vx",
                        "cmd_vy",
                        "cmd_vz",
                        "cmd_wx",
                        "cmd_wy",
                        "cmd_wz",
                        "req_vx",
                        "req_vy",
                        "req_vz",
                        "req_wx",
                        "req_wy",
                        "req_wz",
                        "error_u_px",
                        "error_v_px",
                        "error_px",
                        "depth_error_m",
                        "misorientation_deg",
                        "theta_star_deg",
                        "rcm_error_m",
                        "lyapunov_V",
                        "servo_status",
                        "safety_state",
                        "safety_flags",
                        "q0",
                        "q1",
                        "q2",
                        "q3",
                        "q4",
                        "q5",
                        "tick_us"})
    cols.push_back(c);
  if (extended)
    for (const char* c : {"frame", "late", "backend_status", "events"}) cols.push_back(c);
  return cols;
}

void tick_log_row(const TickRecord& r, bool extended, std::vector<double>& row) {
  row.clear();
  row.push_back(r.t);
  add_matrix_values(row, r.T_base_ee);
  add_matrix_values(row, r.T_base_cam);
  for (int i = 0; i < 3; ++i) row.push_back(r.tip_base(i));
  row.insert(row.end(),
             {r.meas_px.x(), r.meas_px.y(), r.meas_depth, r.age < 1e8 ? r.age : NAN, r.true_px.x(),
              r.true_px.y(), r.true_depth, r.target_px.x(), r.target_px.y(), r.target_depth});
  for (int i = 0; i < 6; ++i) row.push_back(r.cmd(i));
  for (int i = 0; i < 6; ++i) row.push_back(r.req(i));
  row.insert(row.end(), {r.err_px.x(), r.err_px.y(), r.err_px.norm(), r.depth_err, r.mis_deg,
                         r.theta_deg, r.rcm, r.V, static_cast<double>(r.servo_status),
                         static_cast<double>(r.safety_state), static_cast<double>(r.flags)});
  for (int i = 0; i < 6; ++i) row.push_back(r.q(i));
  row.push_back(r.tick_us);
  if (extended)
    row.insert(row.end(), {static_cast<double>(r.frame), r.late ? 1.0 : 0.0,
                           static_cast<double>(r.backend_status), static_cast<double>(r.events)});
}

double percentile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double idx = std::clamp(p, 0.0, 1.0) * (v.size() - 1);
  const size_t i = static_cast<size_t>(idx);
  const double f = idx - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

double mean_finite(const std::vector<double>& v) {
  double s = 0;
  long n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : NAN;
}

nlohmann::json nullable(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

ConvergenceTracker::ConvergenceTracker(double segment_length_s, double converged_px,
                                       double depth_lo_m, double depth_hi_m)
    : seg_len_(segment_length_s), converged_px_(converged_px), lo_(depth_lo_m), hi_(depth_hi_m) {
  if (!(segment_length_s > 0.0))
    throw std::invalid_argument("ConvergenceTracker: segment length must be > 0");
}

void ConvergenceTracker::push(double t, double err_px, double depth_m, double rcm_m) {
  const int sg = static_cast<int>(std::max(0.0, t) / seg_len_);
  while (static_cast<int>(segments_.size()) <= sg) {
    segments_.push_back({});
    segments_.back().start_s = (segments_.size() - 1) * seg_len_;
  }
  Segment& s = segments_.back();
  const bool ok_now =
      std::isfinite(err_px) && err_px < converged_px_ && depth_m >= lo_ && depth_m <= hi_;
  if (ok_now && s.converged_at_s < 0) s.converged_at_s = t - s.start_s;
  if (!ok_now) s.converged_at_s = -1;  // must stay converged to the segment's end
  s.end_err_px = err_px;
  s.end_depth_m = depth_m;
  s.max_rcm_m = std::max(s.max_rcm_m, rcm_m);
}

bool ConvergenceTracker::all_converged() const {
  if (segments_.empty()) return false;
  for (const Segment& s : segments_)
    if (s.converged_at_s < 0) return false;
  return true;
}

double ConvergenceTracker::worst_time_to_converge_s() const {
  if (!all_converged()) return NAN;
  double w = 0;
  for (const Segment& s : segments_) w = std::max(w, s.converged_at_s);
  return w;
}

double ConvergenceTracker::worst_final_error_px() const {
  double w = NAN;
  for (const Segment& s : segments_)
    if (std::isfinite(s.end_err_px))
      w = std::isfinite(w) ? std::max(w, s.end_err_px) : s.end_err_px;
  return w;
}

nlohmann::json ConvergenceTracker::segments_json() const {
  nlohmann::json a = nlohmann::json::array();
  for (const Segment& s : segments_)
    a.push_back({{"start_s", s.start_s},
                 {"time_to_converge_s",
                  s.converged_at_s >= 0 ? nlohmann::json(s.converged_at_s) : nlohmann::json()},
                 {"final_error_px", nullable(s.end_err_px)},
                 {"final_depth_m", nullable(s.end_depth_m)},
                 {"max_rcm_error_m", s.max_rcm_m}});
  return a;
}

nlohmann::json loop_summary_json(const std::vector<TickRecord>& ticks,
                                 const ConvergenceTracker& conv) {
  if (ticks.empty()) throw std::invalid_argument("loop_summary_json: no ticks");
  std::vector<double> mis, tick_us;
  mis.reserve(ticks.size());
  tick_us.reserve(ticks.size());
  double max_rcm = 0;
  long stale = 0, faults = 0, limited = 0, late = 0;
  using control::SafetyState;
  for (const TickRecord& r : ticks) {
    mis.push_back(r.mis_deg);
    tick_us.push_back(r.tick_us);
    max_rcm = std::max(max_rcm, r.rcm);
    stale += r.safety_state == static_cast<int>(SafetyState::kStale);
    faults += r.safety_state == static_cast<int>(SafetyState::kFault);
    limited += r.safety_state == static_cast<int>(SafetyState::kLimited);
    late += r.late;
  }
  const TickRecord& last = ticks.back();
  const double final_depth = last.check_depth();
  return {
      {"time_to_converge_s", nullable(conv.worst_time_to_converge_s())},
      {"final_error_px", nullable(last.err_px.norm())},
      {"final_measured_error_px", nullable((last.meas_px - last.target_px).norm())},
      {"final_depth_m", nullable(final_depth)},
      {"final_depth_error_m", nullable(final_depth - last.target_depth)},
      {"segments_worst_final_error_px", nullable(conv.worst_final_error_px())},
      {"max_rcm_error_m", max_rcm},
      {"misorientation_mean_deg", nullable(mean_finite(mis))},
      {"misorientation_p95_deg", nullable(percentile(mis, 0.95))},
      {"misorientation_max_deg", nullable(percentile(mis, 1.0))},
      {"control",
       {{"ticks", static_cast<long>(ticks.size())},
        {"late_ticks", late},
        {"tick_time_p50_us", nullable(percentile(tick_us, 0.5))},
        {"tick_time_p99_us", nullable(percentile(tick_us, 0.99))}}},
      {"safety", {{"stale_ticks", stale}, {"limited_ticks", limited}, {"fault_ticks", faults}}},
      {"segments", conv.segments_json()},
  };
}

std::string report_number(const nlohmann::json& j, int precision) {
  if (!j.is_number()) return "n/a";
  std::ostringstream s;
  s << std::setprecision(precision) << j.get<double>();
  return s.str();
}

std::string loop_summary_markdown(const nlohmann::json& s, double target_depth_m, double depth_lo_m,
                                  double depth_hi_m, double converged_px) {
  auto num = [](const nlohmann::json& j) { return report_number(j); };
  std::ostringstream md;
  md << "| quantity | value |\n|---|---|\n"
     << "| final 2-D error [px] | " << num(s["final_error_px"]) << " |\n"
     << "| final measured 2-D error [px] | " << num(s["final_measured_error_px"]) << " |\n"
     << "| final tip depth [m] (target " << target_depth_m << ", band [" << depth_lo_m << ", "
     << depth_hi_m << "]) | " << num(s["final_depth_m"]) << " |\n"
     << "| time to converge [s] (< " << converged_px << " px, depth in band, per segment, worst) | "
     << num(s["time_to_converge_s"]) << " |\n"
     << "| worst segment-end 2-D error [px] | " << num(s["segments_worst_final_error_px"]) << " |\n"
     << "| max RCM error [mm] | " << num(nlohmann::json(s["max_rcm_error_m"].get<double>() * 1e3))
     << " |\n"
     << "| misorientation mean / p95 / max [deg] | " << num(s["misorientation_mean_deg"]) << " / "
     << num(s["misorientation_p95_deg"]) << " / " << num(s["misorientation_max_deg"]) << " |\n"
     << "| control tick p50 / p99 [us], late ticks | " << num(s["control"]["tick_time_p50_us"])
     << " / " << num(s["control"]["tick_time_p99_us"]) << ", " << s["control"]["late_ticks"]
     << " |\n"
     << "| safety: stale / limited / fault ticks | " << s["safety"]["stale_ticks"] << " / "
     << s["safety"]["limited_ticks"] << " / " << s["safety"]["fault_ticks"] << " |\n";
  return md.str();
}

}  // namespace lapfov::runtime
