#include "servo_report.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lapfov::deploy {

void apply_servo_options(const ServoOptions& o, control::ServoModel& model) {
  if (o.K_s.size() != 4) throw std::invalid_argument("--ks needs 4 values");
  if (o.K_r.size() != 2) throw std::invalid_argument("--kr needs 2 values");
  model.gains.K_s = Eigen::Vector4d(o.K_s[0], o.K_s[1], o.K_s[2], o.K_s[3]);
  model.gains.K_r = Eigen::Vector2d(o.K_r[0], o.K_r[1]);
  model.gains.k_theta = o.k_theta;
  model.gains.k_d = o.k_d;
  model.gains.ki_theta = o.ki_theta;
  model.gains.insertion_unit_m = o.insertion_unit_m;
  model.orientation = control::parse_orientation_mode(o.orientation);
  model.jacobian = control::parse_image_jacobian(o.jacobian);
}

control::SafetyLimits safety_limits(const ServoOptions& o) {
  control::SafetyLimits limits;
  limits.max_linear_speed_mps = o.max_linear_speed_mps;
  limits.max_angular_speed_radps = o.max_angular_speed_radps;
  limits.max_linear_accel_mps2 = o.max_linear_accel_mps2;
  limits.max_angular_accel_radps2 = o.max_angular_accel_radps2;
  limits.max_rcm_error_m = o.max_rcm_error_m;
  limits.stale_after_s = o.stale_after_s;
  return limits;
}

void add_servo_options(CLI::App& app, ServoOptions& o) {
  app.add_option("--orientation", o.orientation, "orientation task: none|ivp|mrc")
      ->capture_default_str();
  app.add_option("--jacobian", o.jacobian,
                 "image Jacobian: full (exact, L_p J_de) | paper (J_img J_d, translation only)")
      ->capture_default_str();
  app.add_option("--rate", o.rate_hz, "control rate [Hz]: 125 (UR CB3) or 500 (e-series)")
      ->capture_default_str();
  app.add_option("--ks", o.K_s, "K_s diagonal on [v_z, w_x, w_y, w_z] (paper 3e-3 1 1 1)")
      ->expected(4)
      ->capture_default_str();
  app.add_option("--kr", o.K_r, "K_r diagonal, RCM gain [1/s]")->expected(2)->capture_default_str();
  app.add_option("--k-theta", o.k_theta, "roll gain [1/s]")->capture_default_str();
  app.add_option("--k-d", o.k_d, "depth gain [1/s]")->capture_default_str();
  app.add_option("--ki-theta", o.ki_theta, "integral roll gain [1/s^2]; 0 = paper (P only)")
      ->capture_default_str();
  app.add_option("--insertion-unit", o.insertion_unit_m,
                 "length unit of v_z in the 4-dof task space [m]: 1e-3 = mm (default, our "
                 "reading of the paper), 1 = literal SI")
      ->capture_default_str();
  app.add_option("--target-depth", o.target_depth_m, "target tip depth [m]")->capture_default_str();
  app.add_option("--depth-lo", o.depth_lo_m, "target depth interval low end [m]")
      ->capture_default_str();
  app.add_option("--depth-hi", o.depth_hi_m, "target depth interval high end [m]")
      ->capture_default_str();
  app.add_option("--spiral-radius", o.spiral_radius_m, "final spiral radius [m]")
      ->capture_default_str();
  app.add_option("--spiral-turns", o.spiral_turns, "spiral turns")->capture_default_str();
  app.add_option("--spiral-hold", o.spiral_hold_s, "still time before and after the spiral [s]")
      ->capture_default_str();
  app.add_option("--relocate-period", o.relocate_period_s, "time between tool relocations [s]")
      ->capture_default_str();
  app.add_option("--relocate-step", o.relocate_step_m, "relocation distance scale [m]")
      ->capture_default_str();
  app.add_option("--converged-px", o.converged_px,
                 "convergence: image error below this [px] and depth in the interval")
      ->capture_default_str();
  app.add_option("--max-linear-speed", o.max_linear_speed_mps, "safety [m/s]")
      ->capture_default_str();
  app.add_option("--max-angular-speed", o.max_angular_speed_radps, "safety [rad/s]")
      ->capture_default_str();
  app.add_option("--max-linear-accel", o.max_linear_accel_mps2, "safety [m/s^2]")
      ->capture_default_str();
  app.add_option("--max-angular-accel", o.max_angular_accel_radps2, "safety [rad/s^2]")
      ->capture_default_str();
  app.add_option("--max-rcm-error", o.max_rcm_error_m, "safety: RCM-error stop [m]")
      ->capture_default_str();
  app.add_option("--stale-after", o.stale_after_s,
                 "safety watchdog: a measurement older than this [s] ramps the command down")
      ->capture_default_str();
}

double percentile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double idx = p * (v.size() - 1);
  const size_t i = static_cast<size_t>(idx);
  const double f = idx - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

void add_matrix_columns(std::vector<std::string>& cols, const std::string& name) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) cols.push_back(name + "_" + std::to_string(r) + std::to_string(c));
}

void add_matrix_values(std::vector<double>& row, const core::Mat4& T) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) row.push_back(T(r, c));
}

std::vector<std::string> servo_log_columns() {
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
  return cols;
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
