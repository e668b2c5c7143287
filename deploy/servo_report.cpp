#include "servo_report.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "lapfov/app/option_rows.hpp"

namespace lapfov::deploy {

namespace {
// The flag and unit of each ceilinged safety limit (add_servo_options binds the same members).
std::pair<const char*, const char*> limit_flag(double control::SafetyLimits::*field) {
  using L = control::SafetyLimits;
  if (field == &L::max_linear_speed_mps) return {"--max-linear-speed", "m/s"};
  if (field == &L::max_angular_speed_radps) return {"--max-angular-speed", "rad/s"};
  if (field == &L::max_linear_accel_mps2) return {"--max-linear-accel", "m/s^2"};
  if (field == &L::max_angular_accel_radps2) return {"--max-angular-accel", "rad/s^2"};
  if (field == &L::max_rcm_error_m) return {"--max-rcm-error", "m"};
  return {"--stale-after", "s"};
}
}  // namespace

void ServoOptions::validate() const {
  if (rate_hz != 125 && rate_hz != 500) throw std::invalid_argument("--rate must be 125 or 500");
  if (K_s.size() != 4) throw std::invalid_argument("--ks needs 4 values");
  if (K_r.size() != 2) throw std::invalid_argument("--kr needs 2 values");
  if (!(depth_lo_m > 0 && depth_lo_m <= target_depth_m && target_depth_m <= depth_hi_m))
    throw std::invalid_argument("need 0 < --depth-lo <= --target-depth <= --depth-hi");
  if (!(converged_px > 0.0)) throw std::invalid_argument("--converged-px must be > 0");
  script.validate();
  validate_safety_options(limits);
}

void validate_safety_options(const control::SafetyLimits& limits) {
  if (!limits.allow_unsafe_limits)
    if (const auto e = control::first_ceiling_excess(limits)) {
      const auto [flag, unit] = limit_flag(e->field);
      std::ostringstream m;
      m << flag << " " << e->value << " " << unit << " is beyond the hard ceiling " << e->ceiling
        << " " << unit << " of a laparoscope holder (--allow-unsafe-limits to override)";
      throw std::invalid_argument(m.str());
    }
  limits.validate();
}

void apply_servo_options(const ServoOptions& o, control::ServoModel& model) {
  o.validate();
  model.gains.K_s = Eigen::Vector4d(o.K_s[0], o.K_s[1], o.K_s[2], o.K_s[3]);
  model.gains.K_r = Eigen::Vector2d(o.K_r[0], o.K_r[1]);
  model.gains.k_theta = o.k_theta;
  model.gains.k_d = o.k_d;
  model.gains.ki_theta = o.ki_theta;
  model.gains.insertion_unit_m = o.insertion_unit_m;
  model.orientation = control::parse_orientation_mode(o.orientation);
  model.jacobian = control::parse_image_jacobian(o.jacobian);
}

sim::ToolScriptOptions ServoOptions::servo_sim_script() {
  sim::ToolScriptOptions s;
  s.spiral_radius_m = 0.08;
  s.spiral_turns = 2.0;
  s.spiral_hold_s = 5.0;
  s.relocate_period_s = 15.0;
  s.relocate_step_m = 0.035;
  s.jump_at_start = true;  // servo_sim starts on target: the first jump is at t = 0
  // Jumps of ~150 px at 0.1 m that stay inside the oblique scope's view.
  s.relocate_offsets = {Eigen::Vector2d(0.8, 0.5), Eigen::Vector2d(0.0, 1.0),
                        Eigen::Vector2d(-0.8, 0.3), Eigen::Vector2d(-0.3, -0.7),
                        Eigen::Vector2d(0.5, -0.5)};
  return s;
}

void add_servo_options(CLI::App& app, ServoOptions& o) {
  app::add_option_rows(
      app, {{"--orientation", &o.orientation, "orientation task: none|ivp|mrc"},
            {"--jacobian", &o.jacobian,
             "image Jacobian: full (exact, L_p J_de) | paper (J_img J_d, translation only)"},
            {"--rate", &o.rate_hz, "control rate [Hz]: 125 (UR CB3) or 500 (e-series)"}});
  app.add_option("--ks", o.K_s, "K_s diagonal on [v_z, w_x, w_y, w_z] (paper 3e-3 1 1 1)")
      ->expected(4);
  app.add_option("--kr", o.K_r, "K_r diagonal, RCM gain [1/s]")->expected(2);
  app::add_option_rows(
      app,
      {{"--k-theta", &o.k_theta, "roll gain [1/s]"},
       {"--k-d", &o.k_d, "depth gain [1/s]"},
       {"--ki-theta", &o.ki_theta, "integral roll gain [1/s^2]; 0 = paper (P only)"},
       {"--insertion-unit", &o.insertion_unit_m,
        "length unit of v_z in the 4-dof task space [m]: 1e-3 = mm (default, our reading of the "
        "paper), 1 = literal SI"},
       {"--target-depth", &o.target_depth_m, "target tip depth [m]"},
       {"--depth-lo", &o.depth_lo_m, "target depth interval low end [m]"},
       {"--depth-hi", &o.depth_hi_m, "target depth interval high end [m]"},
       {"--spiral-radius", &o.script.spiral_radius_m, "final spiral radius [m]"},
       {"--spiral-turns", &o.script.spiral_turns, "spiral turns"},
       {"--spiral-hold", &o.script.spiral_hold_s, "still time before and after the spiral [s]"},
       {"--relocate-period", &o.script.relocate_period_s, "time between tool relocations [s]"},
       {"--relocate-step", &o.script.relocate_step_m, "relocation distance scale [m]"},
       {"--converged-px", &o.converged_px,
        "convergence: image error below this [px] and depth in the interval"}});
  add_safety_options(app, o.limits);
}

void add_ur_options(CLI::App& app, std::string& host, int& port, double& speedl_time_s) {
  app::add_option_rows(
      app, {{"--ur-host", &host, "urscript: controller IPv4 address"},
            {"--ur-port", &port, "urscript: real-time interface port"},
            {"--speedl-time", &speedl_time_s, "urscript: speedl t, host-silence watchdog [s]"}});
}

void add_sim_camera_options(CLI::App& app, const SimCameraFlags& f) {
  app::add_option_rows(
      app,
      {{"--seed", &f.seed, "sim: scene and noise seed"},
       {"--camera-rate", &f.camera_rate_hz, "camera frame rate [Hz] (sim; a folder source's too)"},
       {"--start-depth", &f.start_depth_m, "sim: tip depth of the start view [m]"},
       {"--hfov-deg", &f.hfov_deg,
        "horizontal field of view [deg] (sim; another source without --calibration)"},
       {"--image-width", &f.image_width, "sim camera width [px]"},
       {"--image-height", &f.image_height, "sim camera height [px]"},
       {"--insertion", &f.insertion_m,
        "sources other than sim: the trocar (RCM) is this far behind the lens at the start [m]"},
       {"--time-scale", &f.time_scale,
        "sim backend: simulated seconds per wall second; < 1 gives perception more wall time per "
        "simulated second"}});
}

void add_safety_options(CLI::App& app, control::SafetyLimits& limits) {
  app::add_option_rows(
      app, {{"--max-linear-speed", &limits.max_linear_speed_mps, "safety [m/s]"},
            {"--max-angular-speed", &limits.max_angular_speed_radps, "safety [rad/s]"},
            {"--max-linear-accel", &limits.max_linear_accel_mps2, "safety [m/s^2]"},
            {"--max-angular-accel", &limits.max_angular_accel_radps2, "safety [rad/s^2]"},
            {"--max-rcm-error", &limits.max_rcm_error_m, "safety: RCM-error stop [m]"},
            {"--stale-after", &limits.stale_after_s,
             "safety watchdog: a measurement older than this [s] ramps the command down"},
            {"--allow-unsafe-limits", &limits.allow_unsafe_limits,
             "accept --max-* / --stale-after beyond a laparoscope holder's hard ceilings "
             "(control::kSafetyCeilings, docs/deploy.md)"}});
}

namespace {
std::atomic<int> g_stop_signal{0};
extern "C" void on_stop_signal(int sig) {
  g_stop_signal.store(sig);
}
}  // namespace

const std::atomic<int>& install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop_signal;
}

void ErrorTrace::push(double t, double eu, double ev, double ed, double mis_deg, double rcm_m) {
  t_s.push_back(t);
  e_u_px.push_back(eu);
  e_v_px.push_back(ev);
  e_depth_m.push_back(ed);
  misorientation_deg.push_back(mis_deg);
  rcm_mm.push_back(rcm_m * 1e3);
}

app::Figure error_figure(const std::string& title, const ErrorTrace& tr, double band_lo_m,
                         double band_hi_m) {
  using app::Panel;
  app::Figure fig;
  fig.title = title;
  fig.xlabel = "time [s]";
  Panel p_img{"image error [px]",
              {{"x", tr.t_s, tr.e_u_px, 0x1f77b4}, {"y", tr.t_s, tr.e_v_px, 0xd62728}}};
  Panel p_dep{"depth error [m]", {{"z", tr.t_s, tr.e_depth_m, 0x2ca02c}}};
  p_dep.band_lo = band_lo_m;
  p_dep.band_hi = band_hi_m;
  Panel p_mis{"misorientation [deg]", {{"|phi|", tr.t_s, tr.misorientation_deg, 0x9467bd}}};
  Panel p_rcm{"RCM error [mm]", {{"|e_r|", tr.t_s, tr.rcm_mm, 0xff7f0e}}};
  fig.panels = {p_img, p_dep, p_mis, p_rcm};
  return fig;
}

}  // namespace lapfov::deploy
