// servo_sim: the geometric closed loop of SPEC §4/§9 — UR5 kinematics, a 0-degree scope through
// a fixed trocar, a pinhole camera and an ideal tool-tip measurement (optionally noisy, delayed,
// with dropouts), the scripted tool motion of sim::tool_script_offset, and the same control period
// as deploy (control::control_period: MRC, null-space RCM servo, safety limiter). No rendering.
//
// Writes <out>/servo_log.csv (per tick), <out>/summary.json, <out>/report.md and <out>/errors.png
// (paper Fig. 7), with the log layout and report figures deploy writes (runtime/run_log.hpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/plot.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/control/control_period.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/core/rcm.hpp"
#include "lapfov/runtime/run_log.hpp"
#include "lapfov/sim/tip_sensor.hpp"
#include "servo_report.hpp"

namespace ctl = lapfov::control;
namespace core = lapfov::core;
namespace rt = lapfov::runtime;
using core::Mat3;
using core::Mat4;
using core::Vec3;
using core::Vec6;
using Vec2 = Eigen::Vector2d;

namespace {

constexpr char kAbout[] =
    R"(servo_sim: geometric closed loop of the null-space RCM visual servo (SPEC §9).
UR5 + 0-degree scope through a fixed trocar + pinhole camera + ideal tip measurement.
All units SI (m, rad, s) unless the flag says deg/px. Writes <out>/servo_log.csv,
<out>/summary.json and <out>/errors.png.)";

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Options : lapfov::deploy::ServoOptions {
  std::string motion = "spiral";
  double duration_s = 0.0;  // 0: per-motion default
  std::string out_dir = "servo_sim_out";
  unsigned seed = 1;
  bool quiet = false;
  // scene
  std::vector<double> trocar_m{0.40, 0.0, 0.16};
  double view_tilt_deg = 25.0;
  double insertion_m = 0.05;
  double scope_length_m = 0.30;
  int image_width = 640, image_height = 480;
  double hfov_deg = 70.0;
  lapfov::sim::TipSensorOptions sensor;  // the ideal tip measurement: rate, noise, delay, dropout

  void validate() const {
    ServoOptions::validate();
    if (trocar_m.size() != 3) throw std::invalid_argument("--trocar needs 3 values");
    if (!(duration_s == 0.0 ||
          (duration_s * rate_hz >= 1.0 && duration_s * rate_hz <= lapfov::runtime::kMaxRunTicks)))
      throw std::invalid_argument(
          "--duration must be 0 (the motion's own) or from one control period (1/--rate s) to " +
          std::to_string(static_cast<long>(lapfov::runtime::kMaxRunTicks)) + " ticks (" +
          std::to_string(static_cast<long>(lapfov::runtime::kMaxRunTicks / rate_hz)) + " s at " +
          std::to_string(static_cast<long>(rate_hz)) + " Hz)");
    if (!(insertion_m > 0.0)) throw std::invalid_argument("--insertion must be > 0");
    if (!(scope_length_m > insertion_m))
      throw std::invalid_argument("--scope-length must exceed --insertion");
    if (!(hfov_deg > 1.0 && hfov_deg < 170.0)) throw std::invalid_argument("--hfov out of range");
    sensor.validate();
  }
  double duration() const {  // per motion: static 30 s, relocate 4 periods, spiral 70 s
    if (duration_s > 0.0) return duration_s;
    return motion == "static" ? 30.0 : motion == "relocate" ? 4.0 * script.relocate_period_s : 70.0;
  }
};

/// The start of the run: the controller model (with the reference plane z = 0 in base, a 7 x 7
/// grid 2 cm apart) and the UR5 joints of the start view.
ctl::ControlModel make_model(const Options& o, Vec6& q0) {
  ctl::ControlModel m;
  lapfov::deploy::apply_servo_options(o, m.servo);
  m.servo.camera = core::PinholeCamera::from_hfov(o.image_width, o.image_height, o.hfov_deg * kDeg);
  m.servo.p_base_trocar = Vec3(o.trocar_m[0], o.trocar_m[1], o.trocar_m[2]);
  m.servo.T_ee_cam = core::make_transform(Mat3::Identity(), Vec3(0.0, 0.0, o.scope_length_m));
  const Vec3 view_dir(std::sin(o.view_tilt_deg * kDeg), 0.0, -std::cos(o.view_tilt_deg * kDeg));
  m.servo.T_base_nls =
      core::camera_through_trocar(m.servo.p_base_trocar, view_dir, o.insertion_m, Vec3(0, -1, 0));
  m.servo.validate();
  m.ur5.validate();
  const ctl::IkResult ik =
      ctl::ur5_inverse_numeric(m.ur5, m.servo.T_base_nls * core::inverse(m.servo.T_ee_cam),
                               Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0), 500);
  if (!ik.converged)
    throw std::runtime_error("start pose not reachable by the UR5 (IK residual " +
                             std::to_string(ik.position_error_m) + " m)");
  q0 = ik.q_rad;
  m.ref = ctl::reference_grid(Vec3::Zero(), Vec3::UnitZ(), m.servo.T_base_nls, 7, 0.02);
  return m;
}

struct LoopStats {
  double peak_v = 0, peak_w = 0, peak_v_cam = 0;
  long dropped = 0, captured = 0;  // the sensor's captures and lost captures
  std::string fault;
};

/// The closed loop, tick by tick: ideal (noisy, delayed) measurement, control period, robot.
std::vector<rt::TickRecord> simulate(const Options& o, const ctl::ControlModel& model, Vec6 q,
                                     const lapfov::sim::PlanarToolScript& tool, LoopStats& st) {
  const double dt = 1.0 / o.rate_hz;
  const long n_ticks = std::lround(tool.script.duration_s * o.rate_hz);
  ctl::ControlData data(o.limits);
  lapfov::sim::TipSensor sensor(o.sensor, o.seed);
  const Vec2 target_px(model.servo.camera.cx, model.servo.camera.cy);
  std::vector<rt::TickRecord> ticks(static_cast<std::size_t>(n_ticks));
  std::ostream silent(nullptr);  // --quiet: no progress lines, the final one included
  lapfov::core::Progress progress(n_ticks, "servo_sim " + o.motion + "/" + o.orientation, "ticks",
                                  o.quiet ? silent : std::cerr, 2.0);
  for (long k = 0; k < n_ticks; ++k) {
    const double t = k * dt;
    const Vec3 p_tip = tool.at(t);
    const Mat4 T_base_ee = ctl::ur5_forward(model.ur5, q);
    const Vec3 p_tip_cam =
        core::transform_point(core::inverse(T_base_ee * model.servo.T_ee_cam), p_tip);
    const auto true_px = model.servo.camera.project(p_tip_cam);
    const lapfov::sim::TipCapture& latest =
        sensor.step(t, true_px, p_tip_cam.z(), model.servo.camera);
    ctl::TipMeasurement tm;
    tm.tip_px = latest.px;
    tm.tip_depth_m = latest.depth_m;
    tm.target_px = target_px;
    tm.target_depth_m = o.target_depth_m;
    tm.age_s = t - latest.t_capture_s;
    const auto t0 = std::chrono::steady_clock::now();
    const ctl::ControlOutput out = ctl::control_period(model, data, {T_base_ee, q, dt}, tm);
    rt::TickRecord& r = ticks[static_cast<std::size_t>(k)];
    r.tick_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    rt::record_control_period(model, out, data, tm, t, q, T_base_ee, p_tip, r);
    st.peak_v = std::max(st.peak_v, r.cmd.head<3>().norm());
    st.peak_w = std::max(st.peak_w, r.cmd.tail<3>().norm());
    // Camera-origin speed of the commanded motion.
    const Vec3 v_cam =
        r.cmd.head<3>() + r.cmd.tail<3>().cross(out.T_base_cam.topRightCorner<3, 1>() -
                                                T_base_ee.topRightCorner<3, 1>());
    st.peak_v_cam = std::max(st.peak_v_cam, v_cam.norm());
    q += out.safety.qd_radps * dt;  // the robot: integrate the limited command's joint rates
    progress.advance(1);
  }
  progress.finish();

  st.fault = ctl::to_string(data.limiter.fault());
  st.captured = sensor.captured();
  st.dropped = sensor.dropped();
  return ticks;
}

void write_outputs(const Options& o, const lapfov::sim::PlanarToolScript& tool,
                   const std::vector<rt::TickRecord>& ticks, const LoopStats& st) {
  const double duration = tool.script.duration_s;
  std::vector<double> row;
  lapfov::app::CsvWriter csv(o.out_dir + "/servo_log.csv", rt::tick_log_columns(false));
  lapfov::deploy::ErrorTrace trace;
  rt::ConvergenceTracker conv(lapfov::sim::tool_script_segment_length_s(tool.script),
                              o.converged_px, o.depth_lo_m, o.depth_hi_m);
  double depth_min = 1e9, depth_max = -1e9;
  for (std::size_t k = 0; k < ticks.size(); ++k) {
    const rt::TickRecord& r = ticks[k];
    rt::tick_log_row(r, false, row);
    csv.row(row);
    conv.push(r.t, r.err_px.norm(), r.true_depth, r.rcm);
    if (k % static_cast<std::size_t>(std::max(1, o.rate_hz / 50)) == 0)
      trace.push(r.t, r.err_px.x(), r.err_px.y(), r.depth_err, r.mis_deg, r.rcm);
  }
  for (const auto& s : conv.segments()) {
    depth_min = std::min(depth_min, s.end_depth_m);
    depth_max = std::max(depth_max, s.end_depth_m);
  }
  nlohmann::json summary = rt::loop_summary_json(ticks, conv);
  summary.update({
      {"tool", "servo_sim"},
      {"motion", o.motion},
      {"orientation", o.orientation},
      {"image_jacobian", o.jacobian},
      {"rate_hz", o.rate_hz},
      {"duration_s", duration},
      {"gains",
       {{"K_s", o.K_s},
        {"K_r", o.K_r},
        {"k_theta", o.k_theta},
        {"k_d", o.k_d},
        {"ki_theta", o.ki_theta},
        {"insertion_unit_m", o.insertion_unit_m}}},
      {"measurement",
       {{"camera_rate_hz", o.sensor.rate_hz},
        {"noise_px", o.sensor.noise_px},
        {"noise_depth_m", o.sensor.noise_depth_m},
        {"delay_s", o.sensor.delay_s},
        {"dropout", o.sensor.dropout},
        {"captured", st.captured},
        {"dropped", st.dropped}}},
      {"converged_px", o.converged_px},
      {"segments_final_depth_range_m", {depth_min, depth_max}},
      {"peak_linear_speed_mps", st.peak_v},
      {"peak_angular_speed_radps", st.peak_w},
      {"peak_camera_speed_mps", st.peak_v_cam},
      {"safety_fault", st.fault},
  });
  std::ofstream(o.out_dir + "/summary.json") << summary.dump(2) << "\n";
  const std::string title = "servo_sim " + o.motion + ", orientation " + o.orientation + ", " +
                            std::to_string(o.rate_hz) + " Hz";
  std::ofstream(o.out_dir + "/report.md")
      << "# servo_sim report\n\n"
      << title << ", " << duration << " s.\n\n"
      << rt::loop_summary_markdown(summary, o.target_depth_m, o.depth_lo_m, o.depth_hi_m,
                                   o.converged_px);
  lapfov::app::save_plot(lapfov::deploy::error_figure(title, trace, o.depth_lo_m - o.target_depth_m,
                                                      o.depth_hi_m - o.target_depth_m),
                         o.out_dir + "/errors.png");
  if (!o.quiet)
    std::cout << "servo_sim: " << o.motion << "/" << o.orientation << " final "
              << rt::report_number(summary["final_error_px"]) << " px, depth "
              << rt::report_number(summary["final_depth_m"]) << " m, max RCM "
              << summary["max_rcm_error_m"].get<double>() * 1e3 << " mm, misorientation max "
              << rt::report_number(summary["misorientation_max_deg"]) << " deg, tick p50 "
              << rt::report_number(summary["control"]["tick_time_p50_us"]) << " us -> " << o.out_dir
              << "\n";
}

int run(const Options& o) {
  o.validate();
  const double duration = o.duration();
  std::filesystem::create_directories(o.out_dir);
  Vec6 q;
  const ctl::ControlModel model = make_model(o, q);
  lapfov::sim::ToolScriptOptions script = o.script;
  script.motion = lapfov::sim::parse_tool_motion(o.motion);
  script.duration_s = duration;
  const lapfov::sim::PlanarToolScript tool(script, model.servo.T_base_nls, o.target_depth_m);
  LoopStats stats;
  write_outputs(o, tool, simulate(o, model, q, tool, stats), stats);
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  app.add_option("--motion", o.motion, "scripted tool motion: static|relocate|spiral");
  app.add_option("--duration", o.duration_s,
                 "simulated time [s]; 0 = per motion (static 30, relocate 4 x period, spiral 70)");
  app.add_option("--out", o.out_dir, "output directory");
  app.add_option("--seed", o.seed, "noise/dropout seed");
  app.add_flag("--quiet", o.quiet, "no progress output");
  lapfov::deploy::add_servo_options(app, o);
  app.add_option("--trocar", o.trocar_m, "trocar point in base [m]")->expected(3);
  app.add_option("--view-tilt-deg", o.view_tilt_deg, "start view tilt from vertical [deg]");
  app.add_option("--insertion", o.insertion_m, "lens past the trocar at start [m]");
  app.add_option("--scope-length", o.scope_length_m, "flange to lens along the scope [m]");
  app.add_option("--image-width", o.image_width, "[px]");
  app.add_option("--image-height", o.image_height, "[px]");
  app.add_option("--hfov-deg", o.hfov_deg, "horizontal field of view [deg]");
  app.add_option("--camera-rate", o.sensor.rate_hz,
                 "measurement rate [Hz]; 0 = every control tick");
  app.add_option("--noise-px", o.sensor.noise_px, "tip pixel noise std [px]");
  app.add_option("--noise-depth", o.sensor.noise_depth_m, "tip depth noise std [m]");
  app.add_option("--delay", o.sensor.delay_s, "measurement latency [s]");
  app.add_option("--dropout", o.sensor.dropout, "probability a capture is lost [0,1)");
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"servo_sim", kAbout}, add_options, run);
}
