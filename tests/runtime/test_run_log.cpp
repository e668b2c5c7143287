// The shared run report on a log whose figures are known by construction.
#include <gtest/gtest.h>

#include <cmath>

#include "control/servo_fixture.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/runtime/run_log.hpp"

using namespace lapfov::runtime;

namespace {
// 2 segments of 1 s at 10 Hz: the error falls 10 px -> 1 px in segment 0 (below 5 px from
// t = 0.6 s on), and stays at 8 px in segment 1 (never converges).
std::vector<TickRecord> known_log() {
  std::vector<TickRecord> v;
  for (int k = 0; k < 20; ++k) {
    TickRecord r;
    r.t = 0.1 * k;
    const double e = k < 10 ? 10.0 - k : 8.0;
    r.err_px = Vec2(e, 0.0);
    r.true_depth = 0.1;
    r.target_depth = 0.1;
    r.rcm = 1e-4 * k;
    r.mis_deg = k;  // 0 .. 19
    r.tick_us = 2.0;
    r.safety_state = static_cast<int>(k == 3 ? lapfov::control::SafetyState::kStale
                                             : lapfov::control::SafetyState::kOk);
    v.push_back(r);
  }
  return v;
}
}  // namespace

TEST(RunLog, PercentileInterpolatesAndSkipsNonFinite) {
  EXPECT_DOUBLE_EQ(percentile({1, 2, 3, 4, NAN}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 0.0), 1.0);
  EXPECT_TRUE(std::isnan(percentile({NAN}, 0.5)));
  EXPECT_TRUE(std::isnan(mean_finite({})));
  EXPECT_TRUE(nullable(NAN).is_null());
}

TEST(RunLog, ConvergenceAndSummaryOfAKnownLog) {
  const std::vector<TickRecord> log = known_log();
  ConvergenceTracker conv(1.0, 5.0, 0.08, 0.12);
  for (const TickRecord& r : log) conv.push(r.t, r.err_px.norm(), r.check_depth(), r.rcm);
  ASSERT_EQ(conv.segments().size(), 2u);
  // Error < 5 px from k = 6 (4 px) on: converged at t = 0.6 s after the segment's start.
  EXPECT_NEAR(conv.segments()[0].converged_at_s, 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(conv.segments()[0].end_err_px, 1.0);
  EXPECT_LT(conv.segments()[1].converged_at_s, 0.0);
  EXPECT_FALSE(conv.all_converged());
  EXPECT_TRUE(std::isnan(conv.worst_time_to_converge_s()));
  EXPECT_DOUBLE_EQ(conv.worst_final_error_px(), 8.0);

  const nlohmann::json s = loop_summary_json(log, conv);
  EXPECT_TRUE(s["time_to_converge_s"].is_null());
  EXPECT_DOUBLE_EQ(s["final_error_px"].get<double>(), 8.0);
  EXPECT_DOUBLE_EQ(s["final_depth_m"].get<double>(), 0.1);
  EXPECT_NEAR(s["max_rcm_error_m"].get<double>(), 19e-4, 1e-15);
  EXPECT_DOUBLE_EQ(s["misorientation_mean_deg"].get<double>(), 9.5);
  EXPECT_DOUBLE_EQ(s["misorientation_max_deg"].get<double>(), 19.0);
  EXPECT_NEAR(s["misorientation_p95_deg"].get<double>(), 18.05, 1e-12);
  EXPECT_EQ(s["control"]["ticks"].get<long>(), 20);
  EXPECT_EQ(s["safety"]["stale_ticks"].get<long>(), 1);
  EXPECT_EQ(s["segments"].size(), 2u);
  const std::string md = loop_summary_markdown(s, 0.1, 0.08, 0.12, 5.0);
  EXPECT_NE(md.find("| final 2-D error [px] | 8 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| time to converge [s]"), std::string::npos);
  EXPECT_NE(md.find("n/a"), std::string::npos);  // the unconverged run's time
}

TEST(RunLog, ConvergenceMustHoldToTheSegmentEnd) {
  ConvergenceTracker conv(1.0, 5.0, 0.08, 0.12);
  conv.push(0.0, 1.0, 0.1, 0.0);   // converged at 0
  conv.push(0.5, 9.0, 0.1, 0.0);   // lost
  conv.push(0.7, 1.0, 0.1, 0.0);   // again from 0.7
  conv.push(0.9, 1.0, 0.13, 0.0);  // depth out of band: lost
  EXPECT_LT(conv.segments()[0].converged_at_s, 0.0);
  conv.push(0.95, 1.0, 0.1, 0.0);
  EXPECT_NEAR(conv.segments()[0].converged_at_s, 0.95, 1e-12);
  EXPECT_NEAR(conv.worst_time_to_converge_s(), 0.95, 1e-12);
  EXPECT_THROW(ConvergenceTracker(0.0, 5, 0.08, 0.12), std::invalid_argument);
  EXPECT_THROW(loop_summary_json({}, conv), std::invalid_argument);
}

TEST(RunLog, TickRowMatchesItsColumns) {
  TickRecord r;
  r.t = 1.5;
  r.T_base_cam(0, 3) = 0.25;
  r.err_px = Vec2(3, 4);
  r.frame = 7;
  for (bool extended : {false, true}) {
    const auto cols = tick_log_columns(extended);
    std::vector<double> row;
    tick_log_row(r, extended, row);
    ASSERT_EQ(row.size(), cols.size());
    auto at = [&](const std::string& name) {
      return row[std::find(cols.begin(), cols.end(), name) - cols.begin()];
    };
    EXPECT_EQ(at("time"), 1.5);
    EXPECT_EQ(at("T_base_cam_03"), 0.25);
    EXPECT_EQ(at("error_px"), 5.0);
    if (extended) {
      EXPECT_EQ(at("frame"), 7.0);
    }
  }
}

// Ticks before any measurement (TipMeasurement::none: its tip at the image centre, 0.1 m deep, as
// a placeholder) log no measured tip and, with no ground truth, no error: a run in which nothing
// was ever measured reports n/a, not a converged 0 px at the target depth.
TEST(RunLog, NeverMeasuredTicksReportNoErrorNoDepthAndNoConvergence) {
  using namespace lapfov::control;
  lapfov::control::testing::PeriodFixture f;
  const TipMeasurement none = TipMeasurement::none(f.s.model.camera);
  const Vec3 no_truth = Vec3::Constant(NAN);
  std::vector<TickRecord> log;
  ConvergenceTracker conv(1.0, 5.0, 0.08, 0.12);
  ControlData data{SafetyLimits{}};
  for (int k = 0; k < 10; ++k) {
    const ControlOutput out = control_period(f.model, data, f.state, none);
    TickRecord r;
    record_control_period(f.model, out, data, none, 0.008 * k, f.state.q_rad, f.state.T_base_ee,
                          no_truth, r);
    EXPECT_FALSE(r.meas_px.allFinite());
    EXPECT_TRUE(std::isnan(r.meas_depth));
    EXPECT_FALSE(r.err_px.allFinite());
    EXPECT_TRUE(std::isnan(r.check_depth()));
    conv.push(r.t, r.err_px.norm(), r.check_depth(), r.rcm);
    log.push_back(r);
  }
  const nlohmann::json s = loop_summary_json(log, conv);
  for (const char* key : {"final_error_px", "final_measured_error_px", "final_depth_m",
                          "time_to_converge_s", "segments_worst_final_error_px"})
    EXPECT_TRUE(s[key].is_null()) << key << ": " << s[key];
  EXPECT_FALSE(conv.all_converged());
  // A measured tick logs its measurement and the error from it.
  const ControlOutput out = control_period(f.model, data, f.state, f.m);
  TickRecord r;
  record_control_period(f.model, out, data, f.m, 0.1, f.state.q_rad, f.state.T_base_ee, no_truth,
                        r);
  EXPECT_EQ(r.meas_px, f.m.tip_px);
  EXPECT_EQ(r.meas_depth, f.m.tip_depth_m);
  EXPECT_NEAR((r.err_px - (f.m.tip_px - f.m.target_px)).norm(), 0.0, 1e-12);
}
