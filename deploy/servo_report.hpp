#pragma once
// Shared by the two closed-loop executables, servo_sim and deploy (SPEC §4, §9): the controller,
// motion-script and safety options both take (same flags, same meaning) and the error-versus-time
// figure (paper Fig. 7 layout). The log layout and the report figures are runtime's (run_log.hpp).
#include <atomic>
#include <string>
#include <vector>

#include "lapfov/app/plot.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/runtime/loop_settings.hpp"
#include "lapfov/sim/tool_script.hpp"

namespace CLI {
class App;
}

namespace lapfov::deploy {

/// The options servo_sim and deploy share, with the same flags and meaning: controller gains and
/// task, control rate, target depth band, motion-script shape, convergence threshold and the
/// safety limits. Defaults are servo_sim's; an executable with other defaults sets them before
/// add_servo_options (CLI11 captures defaults at registration).
struct ServoOptions : runtime::LoopSettings {
  ServoOptions() { script = servo_sim_script(); }
  std::string orientation = "mrc", jacobian = "full";
  std::vector<double> K_s{3e-3, 1.0, 1.0, 1.0};
  std::vector<double> K_r{0.5, 0.5};
  double k_theta = 1.0, k_d = 0.1, ki_theta = 0.0, insertion_unit_m = 1e-3;
  static sim::ToolScriptOptions servo_sim_script();
  /// Rate, gain sizes, target depth band and script (std::invalid_argument naming the flag).
  void validate() const;
};

/// Registers --orientation, --jacobian, --rate, --ks, --kr, --k-theta, --k-d, --ki-theta,
/// --insertion-unit, --target-depth, --depth-lo, --depth-hi, --spiral-*, --relocate-*,
/// --converged-px and the --max-* / --stale-after safety limits on `app`, bound to `o`.
void add_servo_options(CLI::App& app, ServoOptions& o);
/// The --max-* / --stale-after safety limits and --allow-unsafe-limits alone (add_servo_options
/// includes them), for a tool that drives the arm without the servo.
void add_safety_options(CLI::App& app, control::SafetyLimits& limits);
/// SIGINT / SIGTERM: the handler only stores the signal number in the returned flag (a lock-free
/// store is async-signal-safe); the control thread polls it each tick and brings the arm to rest.
/// SA_RESETHAND: a second signal ends the process at once.
const std::atomic<int>& install_stop_signals();
/// --ur-host, --ur-port and --speedl-time: the UR real-time interface (--backend urscript).
void add_ur_options(CLI::App& app, std::string& host, int& port, double& speedl_time_s);
/// The variables the rendered camera's flags set (deploy's and record_sequence's own defaults).
struct SimCameraFlags {
  unsigned& seed;
  double& camera_rate_hz;
  double& start_depth_m;
  double& hfov_deg;
  int& image_width;
  int& image_height;
  double& insertion_m;
  double& time_scale;
};
/// --seed, --camera-rate, --start-depth, --hfov-deg, --image-width, --image-height, --insertion
/// and --time-scale: the rendered camera (--source sim, the sim backend's pace) and where the
/// trocar lies behind another source's lens.
void add_sim_camera_options(CLI::App& app, const SimCameraFlags& f);
/// Refuses a limit beyond its hard ceiling (naming flag, value and ceiling) unless
/// --allow-unsafe-limits, then SafetyLimits::validate().
void validate_safety_options(const control::SafetyLimits& limits);

/// The controller part of `model` from the options: gains, orientation task and image Jacobian
/// (throws std::invalid_argument on a wrong --ks/--kr size or an unknown mode). Camera, trocar,
/// T_ee_cam and the start view stay the executable's.
void apply_servo_options(const ServoOptions& o, control::ServoModel& model);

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
