#include "lapfov/runtime/deploy_config.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "lapfov/core/enum_names.hpp"
#include "lapfov/runtime/run_log.hpp"

namespace lapfov::runtime {

namespace {
constexpr const char* kSourceNames[] = {"sim", "video", "folder", "hdf5", "camera"};
constexpr const char* kBackendNames[] = {"sim", "urscript", "udp"};
constexpr const char* kMaskNames[] = {"models", "gt"};
constexpr const char* kDepthSourceNames[] = {"model", "gt"};
constexpr const char* kDepthRuleNames[] = {"fixed", "interval"};
constexpr const char* kClockNames[] = {"wall", "simulated"};
}  // namespace

SourceKind parse_source_kind(const std::string& s) {
  return core::enum_parse<SourceKind>(s, kSourceNames, "--source");
}
BackendKind parse_backend_kind(const std::string& s) {
  return core::enum_parse<BackendKind>(s, kBackendNames, "--backend");
}
MaskSource parse_perception_mode(const std::string& s) {
  return core::enum_parse<MaskSource>(s, kMaskNames, "--perception");
}
DepthSource parse_depth_source(const std::string& s) {
  return core::enum_parse<DepthSource>(s, kDepthSourceNames, "--depth-source");
}
DepthRule parse_depth_rule(const std::string& s) {
  return core::enum_parse<DepthRule>(s, kDepthRuleNames, "--depth-rule");
}
ClockKind parse_clock_kind(const std::string& s) {
  return core::enum_parse<ClockKind>(s, kClockNames, "--clock");
}
const char* to_string(SourceKind k) noexcept {
  return core::enum_name(k, kSourceNames);
}
const char* to_string(BackendKind k) noexcept {
  return core::enum_name(k, kBackendNames);
}
const char* to_string(MaskSource k) noexcept {
  return core::enum_name(k, kMaskNames);
}
const char* to_string(DepthSource k) noexcept {
  return core::enum_name(k, kDepthSourceNames);
}
const char* to_string(DepthRule k) noexcept {
  return core::enum_name(k, kDepthRuleNames);
}
const char* to_string(ClockKind k) noexcept {
  return core::enum_name(k, kClockNames);
}

DeployConfig::DeployConfig() {
  limits.stale_after_s = kDeployStaleAfterS;
}

long DeployConfig::ticks() const {
  return std::lround(duration_s * rate_hz);
}

void DeployConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument(m); };
  if ((recorded() || live_camera()) && input.empty())
    fail(std::string("--source ") + to_string(source) + " needs --input");
  if (recorded() && backend == BackendKind::kUrScript)
    fail("--backend urscript with a recorded --source: a recording must never drive a robot");
  if (live_camera() && backend == BackendKind::kUrScript && !calibration)
    fail(
        "--backend urscript with --source camera needs --calibration (the camera's K and "
        "T_ee_cam: calibrate_camera, calibrate_hand_eye)");
  if (calibration && source != SourceKind::kCamera)
    fail(
        "--calibration is for --source camera (sim renders its own camera; recordings carry "
        "theirs)");
  if (!inject.empty() && backend == BackendKind::kUrScript)
    fail(
        "--inject with --backend urscript: injected robot faults command the backend outside the "
        "safety limiter; rehearse faults on --backend sim");
  for (const Fault& f : inject)
    if (f.kind == FaultKind::kUdpBurst && backend != BackendKind::kUdp)
      fail("--inject " + to_string(f) + " needs --backend udp (the bursts go into its link)");
  if (gt_depth() && (source == SourceKind::kVideo || source == SourceKind::kFolder ||
                     source == SourceKind::kCamera))
    fail("--perception gt / --depth-source gt need ground truth: --source sim or hdf5");
  if (live_camera() && time_scale != 1.0)
    fail("--time-scale with --source camera: a live camera runs in wall time (1)");
  if (clock == ClockKind::kSimulated) {
    if (live_camera())
      fail("--clock simulated with --source camera: a live camera runs in wall time");
    if (backend == BackendKind::kUrScript)
      fail("--clock simulated with --backend urscript: a robot's clock runs in wall time");
    if (time_scale != 1.0)
      fail("--time-scale with --clock simulated: the simulated clock runs as fast as the pipeline");
  }
  if (rate_hz != 125 && rate_hz != 500) fail("--rate must be 125 or 500");
  // Every tick's record is kept in memory (the tick must not allocate or do IO): cap the run.
  if (!(duration_s * rate_hz >= 1.0 && duration_s * rate_hz <= kMaxRunTicks))
    fail("--duration must be at least one control period (1/--rate s) and at most " +
         std::to_string(static_cast<long>(kMaxRunTicks)) + " ticks (" +
         std::to_string(static_cast<long>(kMaxRunTicks / rate_hz)) + " s at " +
         std::to_string(static_cast<long>(rate_hz)) + " Hz)");
  if (!(camera_rate_hz > 0.0 && camera_rate_hz <= 120.0))
    fail("--camera-rate must be in (0, 120] Hz");
  if (!(time_scale > 0.0 && time_scale <= 4.0)) fail("--time-scale must be in (0, 4]");
  if (threads < 1) fail("--threads must be >= 1");
  if (!(tip_gate_px >= 0.0)) fail("--tip-gate must be >= 0");
  planning::check_field_stop_frames(field_stop_frames, tip_rule == planning::TipRule::kDistal);
  if (image_width < 32 || image_height < 32)
    fail("--image-width/--image-height must be at least 32 px");
  if (!(hfov_deg > 10.0 && hfov_deg < 150.0)) fail("--hfov-deg must be in (10, 150)");
  if (!(start_depth_m >= 0.04 && start_depth_m <= 0.2))
    fail("--start-depth must be in [0.04, 0.2] m");
  if (!(insertion_m > 0.0)) fail("--insertion must be > 0");
  if (target_px && !target_px->allFinite()) fail("--target-px must be finite");
  if (!(depth_lo_m > 0 && depth_lo_m <= target_depth_m && target_depth_m <= depth_hi_m))
    fail("need 0 < --depth-lo <= --target-depth <= --depth-hi");
  if (!(converged_px > 0.0)) fail("--converged-px must be > 0");
  script.validate();
  gains.validate();
  limits.validate();
}

}  // namespace lapfov::runtime
