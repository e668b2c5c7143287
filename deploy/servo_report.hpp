#pragma once
// Shared by the two closed-loop executables, servo_sim and deploy (SPEC §4, §9): the per-tick log
// columns, the error-versus-time figure (paper Fig. 7 layout) and small statistics, so both write
// the same CSV layout and the same plot.
#include <string>
#include <vector>

#include "lapfov/app/plot.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::deploy {

/// Linear-interpolated percentile p in [0, 1] (0 for an empty vector; NaNs are skipped).
double percentile(std::vector<double> v, double p);

/// `name_00` ... `name_23`: the first three rows of a 4x4 matrix, row-major (SPEC §4).
void add_matrix_columns(std::vector<std::string>& cols, const std::string& name);
void add_matrix_values(std::vector<double>& row, const core::Mat4& T);

/// The per-tick columns both executables write, in order (time, T_base_ee, T_base_cam, tip in
/// base, measured/true/target tip pixel and depth, commanded and requested twist, errors,
/// misorientation, RCM error, statuses, joints, tick time). Executables may append columns.
std::vector<std::string> servo_log_columns();

/// Decimated error traces for the figure.
struct ErrorTrace {
  std::vector<double> t_s, e_u_px, e_v_px, e_depth_m, misorientation_deg, rcm_mm;
  void push(double t, double eu, double ev, double ed, double mis_deg, double rcm_m);
};

/// Paper Fig. 7 layout: x/y image error [px], depth error [m] with the target band shaded
/// ([band_lo, band_hi], relative to the target), plus misorientation [deg] and RCM error [mm].
app::Figure error_figure(const std::string& title, const ErrorTrace& trace, double band_lo_m,
                         double band_hi_m);

}  // namespace lapfov::deploy
