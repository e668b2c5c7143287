// servo_sim: the geometric closed loop of SPEC §4/§9 — UR5 kinematics, a 0-degree scope through
// a fixed trocar, a pinhole camera and an ideal tool-tip measurement (optionally noisy, delayed,
// with dropouts), scripted tool motion, the null-space RCM servo with orientation mode
// none|ivp|mrc, and the safety limiter between controller and robot. No rendering.
//
// Writes <out>/servo_log.csv (per tick), <out>/summary.json, <out>/errors.png (paper Fig. 7).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/plot.hpp"
#include "lapfov/control/orientation.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/control/ur5.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/core/rcm.hpp"
#include "servo_report.hpp"

namespace ctl = lapfov::control;
namespace core = lapfov::core;
using core::Mat3;
using core::Mat4;
using core::Vec3;
using core::Vec6;
using Vec2 = Eigen::Vector2d;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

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
  // measurement
  double camera_rate_hz = 0.0;  // 0: a fresh measurement every control tick
  double noise_px = 0.0, noise_depth_m = 0.0, delay_s = 0.0, dropout = 0.0;

  void validate() const {
    if (motion != "static" && motion != "relocate" && motion != "spiral")
      throw std::invalid_argument("--motion must be static|relocate|spiral");
    if (rate_hz != 125 && rate_hz != 500) throw std::invalid_argument("--rate must be 125 or 500");
    if (K_s.size() != 4) throw std::invalid_argument("--ks needs 4 values");
    if (K_r.size() != 2) throw std::invalid_argument("--kr needs 2 values");
    if (trocar_m.size() != 3) throw std::invalid_argument("--trocar needs 3 values");
    if (!(duration_s >= 0.0)) throw std::invalid_argument("--duration must be >= 0");
    if (!(insertion_m > 0.0)) throw std::invalid_argument("--insertion must be > 0");
    if (!(scope_length_m > insertion_m))
      throw std::invalid_argument("--scope-length must exceed --insertion");
    if (!(hfov_deg > 1.0 && hfov_deg < 170.0)) throw std::invalid_argument("--hfov out of range");
    if (!(dropout >= 0.0 && dropout < 1.0)) throw std::invalid_argument("--dropout in [0, 1)");
    if (!(noise_px >= 0.0 && noise_depth_m >= 0.0 && delay_s >= 0.0 && camera_rate_hz >= 0.0))
      throw std::invalid_argument("noise, delay and camera rate must be >= 0");
    if (!(target_depth_m > 0.0)) throw std::invalid_argument("--target-depth must be > 0");
  }
  double duration() const {
    if (duration_s > 0.0) return duration_s;
    if (motion == "static") return 30.0;
    if (motion == "relocate") return 4.0 * relocate_period_s;
    return 70.0;
  }
};

/// Scripted tool-tip position in base at time t.
struct ToolScript {
  std::string motion;
  Vec3 p0;      // start: on the nls optical axis at the target depth
  Vec3 e1, e2;  // horizontal directions (nls x axis projected, and its normal)
  double duration;
  const Options* o;

  Vec3 at(double t) const {
    if (motion == "static") {
      // Off the image centre and too far: every error is non-zero at the start.
      return p0 + 0.03 * e1 - 0.02 * e2 + Vec3(0, 0, -0.02);
    }
    if (motion == "relocate") {
      // Successive jumps of ~1 x relocate_step (3.5 cm: ~150 px at 0.1 m), each inside the view.
      static const double kOffsets[][2] = {
          {0.8, 0.5}, {0.0, 1.0}, {-0.8, 0.3}, {-0.3, -0.7}, {0.5, -0.5}};
      const int seg = std::min(4, static_cast<int>(t / o->relocate_period_s));
      const double* off = kOffsets[seg];
      const double dz = (seg % 2 == 0) ? -0.015 : 0.012;
      return p0 + o->relocate_step_m * (off[0] * e1 + off[1] * e2) + Vec3(0, 0, dz);
    }
    // spiral: hold, then r grows linearly while turning, out to the radius at the end.
    const double T = std::max(1e-6, duration - 2.0 * o->spiral_hold_s);
    const double s = std::clamp((t - o->spiral_hold_s) / T, 0.0, 1.0);
    const double r = o->spiral_radius_m * s;
    const double ang = 2.0 * kPi * o->spiral_turns * s;
    return p0 + r * (std::cos(ang) * e1 + std::sin(ang) * e2);
  }
};

struct Measurement {
  double t_capture = -1e9;
  Vec2 px = Vec2::Zero();
  double depth_m = 0.0;
};

int run(const Options& o) {
  o.validate();
  const double dt = 1.0 / o.rate_hz;
  const double duration = o.duration();
  const long n_ticks = std::lround(duration * o.rate_hz);
  std::filesystem::create_directories(o.out_dir);

  // ---- scene and models
  ctl::ServoModel model;
  lapfov::deploy::apply_servo_options(o, model);
  model.camera = core::PinholeCamera::from_hfov(o.image_width, o.image_height, o.hfov_deg * kDeg);
  model.p_base_trocar = Vec3(o.trocar_m[0], o.trocar_m[1], o.trocar_m[2]);
  model.T_ee_cam = core::make_transform(Mat3::Identity(), Vec3(0.0, 0.0, o.scope_length_m));
  const Vec3 view_dir(std::sin(o.view_tilt_deg * kDeg), 0.0, -std::cos(o.view_tilt_deg * kDeg));
  const Mat4 T_base_cam0 =
      core::camera_through_trocar(model.p_base_trocar, view_dir, o.insertion_m, Vec3(0, -1, 0));
  model.T_base_nls = T_base_cam0;
  model.validate();

  ctl::Ur5Model ur5;
  ur5.validate();
  const Mat4 T_base_ee0 = T_base_cam0 * core::inverse(model.T_ee_cam);
  const ctl::IkResult ik =
      ctl::ur5_inverse_numeric(ur5, T_base_ee0, Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0), 500);
  if (!ik.converged)
    throw std::runtime_error("start pose not reachable by the UR5 (IK residual " +
                             std::to_string(ik.position_error_m) + " m)");
  Vec6 q = ik.q_rad;

  const ctl::SafetyLimits limits = lapfov::deploy::safety_limits(o);
  ctl::SafetyLimiter limiter(limits);

  // Scene plane (phantom base, z = 0 in base) with the reference grid of the misorientation
  // metric: 7 x 7 points, 2 cm apart, centred where the nls axis meets the plane.
  const ctl::ReferencePoints ref =
      ctl::reference_grid(Vec3::Zero(), Vec3::UnitZ(), T_base_cam0, 7, 0.02);

  ToolScript tool;
  tool.motion = o.motion;
  tool.p0 = core::transform_point(T_base_cam0, Vec3(0, 0, o.target_depth_m));
  Vec3 e1 = T_base_cam0.block<3, 1>(0, 0);
  e1.z() = 0.0;
  tool.e1 = e1.normalized();
  tool.e2 = Vec3::UnitZ().cross(tool.e1);
  tool.duration = duration;
  tool.o = &o;

  // ---- log
  const std::vector<std::string> cols = lapfov::deploy::servo_log_columns();
  lapfov::app::CsvWriter csv(o.out_dir + "/servo_log.csv", cols);

  // ---- loop state
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::deque<Measurement> in_flight;  // captured, not yet delivered (delay)
  Measurement latest;                 // last delivered
  double next_capture_t = 0.0;
  const Vec2 target_px(model.camera.cx, model.camera.cy);
  ctl::ServoData data;

  std::vector<double> tick_us;
  lapfov::deploy::ErrorTrace trace;
  tick_us.reserve(n_ticks);
  double max_rcm = 0, mis_sum = 0, mis_max = 0, peak_v = 0, peak_w = 0, peak_v_cam = 0;
  long faults = 0, stale_ticks = 0, dropped = 0, captured = 0, mis_count = 0;
  // Convergence bookkeeping: per segment (relocate) or whole run.
  const double seg_len = o.motion == "relocate" ? o.relocate_period_s : duration;
  struct Segment {
    double start = 0, converged_at = -1, end_err_px = 0, end_depth_m = 0, max_rcm_m = 0;
  };
  std::vector<Segment> segments;
  lapfov::core::Progress progress(n_ticks, "servo_sim " + o.motion + "/" + o.orientation, "ticks",
                                  std::cerr, o.quiet ? 1e9 : 2.0);

  for (long k = 0; k < n_ticks; ++k) {
    const double t = k * dt;
    const int seg = static_cast<int>(t / seg_len);
    if (seg >= static_cast<int>(segments.size())) {
      segments.push_back({});
      segments.back().start = t;
    }
    const Vec3 p_tip = tool.at(t);
    const Mat4 T_base_ee = ctl::ur5_forward(ur5, q);
    const Mat4 T_base_cam = T_base_ee * model.T_ee_cam;
    const Vec3 p_tip_cam = core::transform_point(core::inverse(T_base_cam), p_tip);
    const auto true_px = model.camera.project(p_tip_cam);

    // Perception: capture at the camera rate; drop, delay, add noise.
    const bool capture_now = o.camera_rate_hz <= 0.0 || t + 1e-12 >= next_capture_t;
    if (capture_now) {
      if (o.camera_rate_hz > 0.0) next_capture_t += 1.0 / o.camera_rate_hz;
      ++captured;
      const bool visible = true_px && model.camera.in_image(*true_px);
      if (!visible || uni(rng) < o.dropout) {
        ++dropped;
      } else {
        Measurement m;
        m.t_capture = t;
        m.px = *true_px + o.noise_px * Vec2(gauss(rng), gauss(rng));
        m.depth_m = p_tip_cam.z() + o.noise_depth_m * gauss(rng);
        in_flight.push_back(m);
      }
    }
    while (!in_flight.empty() && in_flight.front().t_capture + o.delay_s <= t + 1e-12) {
      latest = in_flight.front();
      in_flight.pop_front();
    }
    const double age = t - latest.t_capture;

    // Orientation reference: the affine map of the scene plane, current view -> nls view.
    const ctl::AffineFit fit = ctl::affine_between_views(T_base_cam, model.T_base_nls, ref);

    // ---- control period (timed): servo tick + Jacobian + limiter
    const auto t0 = std::chrono::steady_clock::now();
    ctl::ServoInput in;
    in.T_base_ee = T_base_ee;
    in.tip_px = latest.px;
    in.tip_depth_m = latest.depth_m;
    in.target_px = target_px;
    in.target_depth_m = o.target_depth_m;
    in.dt_s = dt;
    in.A_cam_to_nls = fit.A;
    in.affine_valid = fit.ok;
    const ctl::ServoStatus status = ctl::servo_tick(model, data, in);
    ctl::SafetyInput sin;
    sin.twist_base_ee = data.twist_base_ee;
    sin.q_rad = q;
    sin.J_base_ee = ctl::ur5_jacobian(ur5, q);
    sin.rcm_error_m = data.e_r_m.norm();
    sin.measurement_age_s = age;
    sin.dt_s = dt;
    const ctl::SafetyOutput out = limiter.step(sin);
    const auto t1 = std::chrono::steady_clock::now();
    const double us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    tick_us.push_back(us);

    // ---- metrics on the true state
    const Vec2 e_px = true_px ? Vec2(*true_px - target_px) : Vec2(NAN, NAN);
    const double e_d = p_tip_cam.z() - o.target_depth_m;
    const double mis_deg = fit.ok ? std::abs(ctl::misorientation_rad(fit.A)) / kDeg : NAN;
    const double rcm = data.e_r_m.norm();
    max_rcm = std::max(max_rcm, rcm);
    if (std::isfinite(mis_deg)) {
      mis_sum += mis_deg;
      ++mis_count;
      mis_max = std::max(mis_max, mis_deg);
    }
    peak_v = std::max(peak_v, out.twist_base_ee.head<3>().norm());
    peak_w = std::max(peak_w, out.twist_base_ee.tail<3>().norm());
    {
      // Camera-origin speed of the commanded motion.
      const Vec3 w = out.twist_base_ee.tail<3>();
      const Vec3 v_cam = out.twist_base_ee.head<3>() + w.cross(T_base_cam.topRightCorner<3, 1>() -
                                                               T_base_ee.topRightCorner<3, 1>());
      peak_v_cam = std::max(peak_v_cam, v_cam.norm());
    }
    if (out.state == ctl::SafetyState::kFault) ++faults;
    if (out.state == ctl::SafetyState::kStale) ++stale_ticks;
    Segment& sg = segments.back();
    const bool ok_now = e_px.allFinite() && e_px.norm() < o.converged_px &&
                        p_tip_cam.z() >= o.depth_lo_m && p_tip_cam.z() <= o.depth_hi_m;
    if (ok_now && sg.converged_at < 0) sg.converged_at = t - sg.start;
    if (!ok_now) sg.converged_at = -1;  // must stay converged to the segment's end
    sg.end_err_px = e_px.norm();
    sg.end_depth_m = p_tip_cam.z();
    sg.max_rcm_m = std::max(sg.max_rcm_m, rcm);

    std::vector<double> row;
    row.reserve(cols.size());
    row.push_back(t);
    lapfov::deploy::add_matrix_values(row, T_base_ee);
    lapfov::deploy::add_matrix_values(row, T_base_cam);
    for (int i = 0; i < 3; ++i) row.push_back(p_tip(i));
    row.insert(row.end(), {latest.px.x(), latest.px.y(), latest.depth_m, age,
                           true_px ? true_px->x() : NAN, true_px ? true_px->y() : NAN,
                           p_tip_cam.z(), target_px.x(), target_px.y(), o.target_depth_m});
    for (int i = 0; i < 6; ++i) row.push_back(out.twist_base_ee(i));
    for (int i = 0; i < 6; ++i) row.push_back(data.twist_base_ee(i));
    row.insert(row.end(),
               {e_px.x(), e_px.y(), e_px.norm(), e_d, mis_deg, data.theta_star_rad / kDeg, rcm,
                data.lyapunov_V, static_cast<double>(status), static_cast<double>(out.state),
                static_cast<double>(out.flags)});
    for (int i = 0; i < 6; ++i) row.push_back(q(i));
    row.push_back(us);
    csv.row(row);
    if (k % std::max(1, o.rate_hz / 50) == 0) trace.push(t, e_px.x(), e_px.y(), e_d, mis_deg, rcm);

    // ---- robot: integrate the joint velocities of the limited command.
    q += out.qd_radps * dt;
    progress.advance(1);
  }
  progress.finish();

  // ---- summary
  nlohmann::json seg_json = nlohmann::json::array();
  double worst_end_px = 0, worst_conv = 0;
  bool all_converged = true;
  double depth_min = 1e9, depth_max = -1e9;
  for (const Segment& s : segments) {
    seg_json.push_back({{"start_s", s.start},
                        {"time_to_converge_s", s.converged_at >= 0 ? nlohmann::json(s.converged_at)
                                                                   : nlohmann::json(nullptr)},
                        {"final_error_px", s.end_err_px},
                        {"final_depth_m", s.end_depth_m},
                        {"max_rcm_error_m", s.max_rcm_m}});
    worst_end_px = std::max(worst_end_px, s.end_err_px);
    depth_min = std::min(depth_min, s.end_depth_m);
    depth_max = std::max(depth_max, s.end_depth_m);
    if (s.converged_at < 0) all_converged = false;
    worst_conv = std::max(worst_conv, s.converged_at);
  }
  const Segment& last = segments.back();
  nlohmann::json summary = {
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
       {{"camera_rate_hz", o.camera_rate_hz},
        {"noise_px", o.noise_px},
        {"noise_depth_m", o.noise_depth_m},
        {"delay_s", o.delay_s},
        {"dropout", o.dropout},
        {"captured", captured},
        {"dropped", dropped}}},
      {"time_to_converge_s", all_converged ? nlohmann::json(worst_conv) : nlohmann::json(nullptr)},
      {"converged_px", o.converged_px},
      {"final_error_px", last.end_err_px},
      {"final_depth_m", last.end_depth_m},
      {"final_depth_error_m", last.end_depth_m - o.target_depth_m},
      {"segments_worst_final_error_px", worst_end_px},
      {"segments_final_depth_range_m", {depth_min, depth_max}},
      {"max_rcm_error_m", max_rcm},
      {"misorientation_mean_deg", mis_count ? mis_sum / mis_count : 0.0},
      {"misorientation_max_deg", mis_max},
      {"peak_linear_speed_mps", peak_v},
      {"peak_angular_speed_radps", peak_w},
      {"peak_camera_speed_mps", peak_v_cam},
      {"tick_time_p50_us", lapfov::deploy::percentile(tick_us, 0.5)},
      {"tick_time_p99_us", lapfov::deploy::percentile(tick_us, 0.99)},
      {"safety_fault_ticks", faults},
      {"safety_stale_ticks", stale_ticks},
      {"safety_fault", ctl::to_string(limiter.fault())},
      {"segments", seg_json},
  };
  std::ofstream(o.out_dir + "/summary.json") << summary.dump(2) << "\n";

  // ---- figure (paper Fig. 7: x/y image error, depth error; plus misorientation and RCM error)
  const std::string title = "servo_sim " + o.motion + ", orientation " + o.orientation + ", " +
                            std::to_string(o.rate_hz) + " Hz";
  const lapfov::app::Figure fig = lapfov::deploy::error_figure(
      title, trace, o.depth_lo_m - o.target_depth_m, o.depth_hi_m - o.target_depth_m);
  lapfov::app::save_plot(fig, o.out_dir + "/errors.png");

  if (!o.quiet)
    std::cout << "servo_sim: " << o.motion << "/" << o.orientation << " final " << last.end_err_px
              << " px, depth " << last.end_depth_m << " m, max RCM " << max_rcm * 1e3
              << " mm, misorientation max " << mis_max << " deg, tick p50 "
              << lapfov::deploy::percentile(tick_us, 0.5) << " us -> " << o.out_dir << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "servo_sim: geometric closed loop of the null-space RCM visual servo (SPEC §9).\n"
      "UR5 + 0-degree scope through a fixed trocar + pinhole camera + ideal tip measurement.\n"
      "All units SI (m, rad, s) unless the flag says deg/px. Writes <out>/servo_log.csv,\n"
      "<out>/summary.json and <out>/errors.png.",
      "servo_sim"};
  Options o;
  lapfov::app::add_config_option(app);
  app.add_option("--motion", o.motion, "scripted tool motion: static|relocate|spiral")
      ->capture_default_str();
  app.add_option("--duration", o.duration_s,
                 "simulated time [s]; 0 = per motion (static 30, relocate 4 x period, spiral 70)")
      ->capture_default_str();
  app.add_option("--out", o.out_dir, "output directory")->capture_default_str();
  app.add_option("--seed", o.seed, "noise/dropout seed")->capture_default_str();
  app.add_flag("--quiet", o.quiet, "no progress output");
  lapfov::deploy::add_servo_options(app, o);
  app.add_option("--trocar", o.trocar_m, "trocar point in base [m]")
      ->expected(3)
      ->capture_default_str();
  app.add_option("--view-tilt-deg", o.view_tilt_deg, "start view tilt from vertical [deg]")
      ->capture_default_str();
  app.add_option("--insertion", o.insertion_m, "lens past the trocar at start [m]")
      ->capture_default_str();
  app.add_option("--scope-length", o.scope_length_m, "flange to lens along the scope [m]")
      ->capture_default_str();
  app.add_option("--image-width", o.image_width, "[px]")->capture_default_str();
  app.add_option("--image-height", o.image_height, "[px]")->capture_default_str();
  app.add_option("--hfov-deg", o.hfov_deg, "horizontal field of view [deg]")->capture_default_str();
  app.add_option("--camera-rate", o.camera_rate_hz, "measurement rate [Hz]; 0 = every control tick")
      ->capture_default_str();
  app.add_option("--noise-px", o.noise_px, "tip pixel noise std [px]")->capture_default_str();
  app.add_option("--noise-depth", o.noise_depth_m, "tip depth noise std [m]")
      ->capture_default_str();
  app.add_option("--delay", o.delay_s, "measurement latency [s]")->capture_default_str();
  app.add_option("--dropout", o.dropout, "probability a capture is lost [0,1)")
      ->capture_default_str();
  return lapfov::app::run_main(app, argc, argv, [&] { return run(o); });
}
