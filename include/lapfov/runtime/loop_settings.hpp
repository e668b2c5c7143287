#pragma once
// What every closed loop of the product shares, with the same flags in `deploy` and `servo_sim`:
// the control rate, the target depth band, the convergence threshold, the safety limits and the
// shape of the simulated instrument's motion. DeployConfig and servo_sim's options derive from it,
// so the shared settings are written once and copied as one.
#include "lapfov/control/safety.hpp"
#include "lapfov/sim/tool_script.hpp"

namespace lapfov::runtime {

struct LoopSettings {
  int rate_hz = 125;  ///< control rate [Hz]: 125 (UR CB3) or 500 (e-series)
  double target_depth_m = 0.10, depth_lo_m = 0.08, depth_hi_m = 0.12;  ///< [m]
  double converged_px = 5.0;      ///< a segment has converged inside this image error [px]
  control::SafetyLimits limits;   ///< defaults: control::SafetyLimits' own (SPEC §9)
  sim::ToolScriptOptions script;  ///< the simulated instrument's motion
};

}  // namespace lapfov::runtime
