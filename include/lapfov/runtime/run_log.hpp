#pragma once
// The run log and report both closed loops share (SPEC §4, §9): one record per control tick, the
// per-tick CSV layout, convergence segments, percentiles and the summary figures that `servo_sim`
// and `deploy` both report (JSON for machines, a Markdown table for people).
//
//   ConvergenceTracker conv(segment_length_s, converged_px, depth_lo, depth_hi);
//   for (const TickRecord& r : ticks) conv.push(r.t, r.err_px.norm(), depth, r.rcm);
//   nlohmann::json j = loop_summary_json(ticks, conv, truth_errors);
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapfov/control/control_period.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::runtime {

using Vec2 = Eigen::Vector2d;

/// The most control ticks a run keeps (every tick's record is preallocated, so this bounds a
/// run's memory: 1200 s at 125 Hz, 300 s at 500 Hz). deploy and servo_sim refuse a longer
/// --duration.
inline constexpr double kMaxRunTicks = 150000.0;

/// One control tick (preallocated; the control thread writes by index and never allocates).
struct TickRecord {
  double t = 0;  ///< robot clock [s]
  core::Mat4 T_base_ee = core::Mat4::Identity(), T_base_cam = core::Mat4::Identity();
  core::Vec3 tip_base = core::Vec3::Constant(NAN);  ///< true tool point in base (sim only)
  /// The measured tip the servo used [px], its depth [m] and age [s]; NaN (age 1e9) on a tick
  /// without a measurement: none yet, one flagged invalid, or the stop ramp.
  Vec2 meas_px = Vec2::Zero();
  double meas_depth = 0, age = 0;
  Vec2 true_px = Vec2::Constant(NAN);  ///< true tool point [px] (sim only)
  double true_depth = NAN;             ///< true tool depth [m] (sim only)
  Vec2 target_px = Vec2::Zero();
  double target_depth = 0;
  core::Vec6 cmd = core::Vec6::Zero(), req = core::Vec6::Zero();  ///< limited / requested twist
  Vec2 err_px = Vec2::Zero();  ///< true (else measured) tip minus target [px]
  double depth_err = 0, mis_deg = NAN, theta_deg = 0, rcm = 0, V = 0;
  int servo_status = 0, safety_state = 0, backend_status = 0;
  std::uint32_t flags = 0;
  core::Vec6 q = core::Vec6::Zero();
  double tick_us = 0;
  std::uint64_t frame = 0;   ///< the perception frame the measurement came from (0: none)
  bool late = false;         ///< the loop fell more than a period behind
  std::uint32_t events = 0;  ///< TickEvent bits: what the loop itself did about a fault
  /// The depth the convergence check uses: the true one where known, else the measured one.
  double check_depth() const { return std::isfinite(true_depth) ? true_depth : meas_depth; }
};

/// What the control loop did on a tick, beside the limiter (TickRecord::events, column `events`).
enum TickEvent : std::uint32_t {
  kEventMeasurementInvalid = 1u << 0,  ///< perception flagged its measurement: treated as none
  kEventBackendError = 1u << 1,        ///< no robot state this tick: nothing was commanded
  kEventClockFault = 1u << 2,          ///< the robot clock did not advance
  kEventStopping = 1u << 3,            ///< ramping down to rest before the backend's stop
};

/// The record of one control period (everything but tick_us, the truth and the frame fields).
/// `true_tool_base`: the true tool point where the loop knows it (sim), else NaN; the errors are
/// then taken from it, else from the measurement.
void record_control_period(const control::ControlModel& model, const control::ControlOutput& out,
                           const control::ControlData& data, const control::TipMeasurement& m,
                           double t_s, const core::Vec6& q_rad, const core::Mat4& T_base_ee,
                           const core::Vec3& true_tool_base, TickRecord& r) noexcept;

/// `name_00` ... `name_23`: the first three rows of a 4x4 matrix, row-major (SPEC §4).
void add_matrix_columns(std::vector<std::string>& cols, const std::string& name);

/// The per-tick CSV columns, in order; `extended` adds deploy's frame, late and backend_status.
std::vector<std::string> tick_log_columns(bool extended);
/// One CSV row of `r` in the order of tick_log_columns(extended).
void tick_log_row(const TickRecord& r, bool extended, std::vector<double>& row);

/// Linear-interpolated percentile p in [0, 1] over the finite values; NaN when there is none.
double percentile(std::vector<double> v, double p);
/// Mean of the finite values; NaN when there is none.
double mean_finite(const std::vector<double>& v);
/// A number, or JSON null when it is not finite.
nlohmann::json nullable(double v);

/// Convergence bookkeeping per segment (a relocate period, or the whole run): the time from the
/// segment's start after which the error stays below `converged_px` with the depth in the band.
class ConvergenceTracker {
 public:
  struct Segment {
    double start_s = 0, converged_at_s = -1, end_err_px = NAN, end_depth_m = NAN, max_rcm_m = 0;
  };
  ConvergenceTracker(double segment_length_s, double converged_px, double depth_lo_m,
                     double depth_hi_m);
  void push(double t, double err_px, double depth_m, double rcm_m);
  const std::vector<Segment>& segments() const { return segments_; }
  bool all_converged() const;
  double worst_time_to_converge_s() const;  ///< NaN unless all converged
  double worst_final_error_px() const;
  nlohmann::json segments_json() const;

 private:
  double seg_len_, converged_px_, lo_, hi_;
  std::vector<Segment> segments_;
};

/// The figures both loops report, from their tick records: final error and depth, time to
/// converge, worst segment end, max RCM error, misorientation mean / p95 / max, control-tick
/// time p50 / p99, safety state counts and the segments.
nlohmann::json loop_summary_json(const std::vector<TickRecord>& ticks,
                                 const ConvergenceTracker& conv);

/// The Markdown table rows of loop_summary_json (`| quantity | value |`), for both reports.
std::string loop_summary_markdown(const nlohmann::json& summary, double target_depth_m,
                                  double depth_lo_m, double depth_hi_m, double converged_px);

/// Formats a JSON number for a report ("n/a" for null).
std::string report_number(const nlohmann::json& j, int precision = 3);

}  // namespace lapfov::runtime
