#include "servo_report.hpp"

#include <algorithm>
#include <cmath>

namespace lapfov::deploy {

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
