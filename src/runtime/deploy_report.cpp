// The report of a deploy run: report.json (the shared loop figures plus perception, control and
// safety counters), report.md and the per-frame perception log layout.
#include <sstream>

#include "lapfov/runtime/deployment.hpp"

namespace lapfov::runtime {

std::vector<std::string> frame_log_columns() {
  return {"t_capture_s",  "tip_found",   "tip_u_px",        "tip_v_px",     "depth_m",
          "gt_tip_u_px",  "gt_tip_v_px", "gt_depth_m",      "tip_error_px", "depth_error_m",
          "latency_ms",   "frame_ms",    "segmentation_ms", "depth_ms",     "fault",
          "host_stamp_s", "source_frame"};
}

void frame_log_row(const FrameStat& f, std::vector<double>& row) {
  row = {f.t_capture_s,
         f.tip_found ? 1.0 : 0.0,
         f.tip_u_px,
         f.tip_v_px,
         f.depth_m,
         f.gt_tip_u_px,
         f.gt_tip_v_px,
         f.gt_depth_m,
         f.tip_err_px,
         f.depth_err_m,
         f.latency_ms,
         f.grab_ms,
         f.seg_ms,
         f.depth_ms,
         static_cast<double>(f.fault),
         f.host_stamp_s,
         static_cast<double>(f.source_frame)};
}

std::string deploy_title(const Deployment& dep) {
  const DeployConfig& c = dep.config();
  std::ostringstream t;
  t << "deploy " << to_string(c.source)
    << (c.source == SourceKind::kSim ? std::string("/") + sim::to_string(c.script.motion) : "")
    << ", perception " << to_string(c.masks)
    << (c.masks == MaskSource::kSegmenter && c.gt_depth() ? " (GT depth)" : "") << ", orientation "
    << control::to_string(c.orientation) << ", " << c.rate_hz << " Hz";
  return t.str();
}

namespace {
// --field-stop: "off", the circle found, "none found" or "not fitted (fewer than N frames)".
nlohmann::json field_stop_json(const DeployConfig& c, const RunLog& log) {
  if (c.field_stop_frames <= 0) return "off: entries from the image border";
  if (!log.field_stop_fitted)
    return "not fitted: fewer than " + std::to_string(c.field_stop_frames) + " frames";
  if (!log.field_stop) return "none found: entries from the image border";
  const planning::FieldStop& f = *log.field_stop;
  return {{"centre_px", {f.centre_px.x, f.centre_px.y}},
          {"radius_px", f.radius_px},
          {"rms_px", f.rms_px},
          {"fitted_on_frames", c.field_stop_frames}};
}
std::string field_stop_text(const nlohmann::json& f) {
  if (f.is_string()) return f.get<std::string>();
  std::ostringstream t;
  t << "circle at (" << report_number(f["centre_px"][0], 4) << ", "
    << report_number(f["centre_px"][1], 4) << ") px, radius " << report_number(f["radius_px"], 4)
    << " px (fitted on " << f["fitted_on_frames"] << " frames)";
  return t.str();
}
}  // namespace

nlohmann::json deploy_summary_json(const Deployment& dep, const RunLog& log) {
  const DeployConfig& c = dep.config();
  ConvergenceTracker conv(c.source == SourceKind::kSim ? sim::tool_script_segment_length_s(c.script)
                                                       : c.duration_s + 1.0,
                          c.converged_px, c.depth_lo_m, c.depth_hi_m);
  for (const TickRecord& r : log.ticks) conv.push(r.t, r.err_px.norm(), r.check_depth(), r.rcm);
  nlohmann::json s = loop_summary_json(log.ticks, conv);
  std::vector<double> lat, tip_err, depth_rel, seg_ms, depth_ms, grab_ms, age;
  for (const FrameStat& f : log.frames) {
    lat.push_back(f.latency_ms);
    seg_ms.push_back(f.seg_ms);
    depth_ms.push_back(f.depth_ms);
    grab_ms.push_back(f.grab_ms);
    tip_err.push_back(f.tip_err_px);
    if (std::isfinite(f.depth_err_m) && f.gt_depth_m > 0)
      depth_rel.push_back(std::abs(f.depth_err_m) / f.gt_depth_m);
  }
  for (const TickRecord& r : log.ticks) age.push_back(r.age < 1e8 ? r.age : NAN);
  const double sim_time = log.ticks.back().t + dep.period_s();
  const long processed = static_cast<long>(log.frames.size());
  auto p = [](const std::vector<double>& v, double q) { return nullable(percentile(v, q)); };
  s.update({
      {"tool", "deploy"},
      {"source", to_string(c.source)},
      {"backend", dep.backend_name()},  // what ran: "dry" when nothing drives a robot
      {"backend_requested", to_string(c.backend)},
      {"perception_mode", to_string(c.masks)},
      {"depth_source", c.gt_depth() ? "gt" : "model"},
      {"models", c.masks == MaskSource::kSegmenter
                     ? nlohmann::json({{"segmentation", c.seg_model},
                                       {"depth", c.gt_depth() ? "" : c.depth_model}})
                     : nlohmann::json()},
      {"target", dep.target_description()},
      {"tip_mode", planning::to_string(c.tip_rule)},
      {"motion", c.source == SourceKind::kSim ? sim::to_string(c.script.motion)
                 : c.live_camera()            ? "live camera"
                                              : "recorded"},
      {"dry_run", !dep.drives_robot()},
      {"closed_loop", dep.drives_robot() ? "yes" : "not applicable: dry run, no robot driven"},
      {"orientation", control::to_string(c.orientation)},
      {"rate_hz", c.rate_hz},
      {"camera_rate_hz", dep.camera_rate_hz()},
      {"time_scale", c.time_scale},
      {"clock", to_string(c.clock)},
      {"duration_s", sim_time},
      {"stop_reason", log.stop_reason},
      {"interrupted", log.stop_request != 0},
      {"stop_request", log.stop_request},
      {"failure", log.failure},
      {"errors_are", dep.has_truth() ? "true tool position (simulator ground truth) vs target"
                                     : "measured tip vs target"},
      {"converged_px", c.converged_px},
      {"wall_time_s", log.wall_s},
  });
  const char* depth_network = c.gt_depth()                 ? "none (ground-truth depth)"
                              : log.depth_beside_segmenter ? "beside the segmenter"
                                                           : "after the segmenter";
  s["perception"] = {{"frames_processed", processed},
                     {"camera_frames", log.camera_frames},
                     {"dropped_frames", log.missed_frames},
                     {"no_tip_frames", log.no_tip_frames},
                     {"gated_frames", log.gated_frames},
                     {"frozen_frames", log.frozen_frames},
                     {"camera_errors", log.camera_errors},
                     {"invalid_frames", log.invalid_frames},
                     {"rate_hz", processed / sim_time},
                     {"latency_ms_p50", p(lat, 0.5)},
                     {"latency_ms_p95", p(lat, 0.95)},
                     {"grab_ms_p50", p(grab_ms, 0.5)},
                     {"segmentation_ms_p50", p(seg_ms, 0.5)},
                     {"depth_ms_p50", p(depth_ms, 0.5)},
                     {"depth_network", depth_network},
                     {"field_stop", field_stop_json(c, log)},
                     {"measurement_age_s_p50", p(age, 0.5)},
                     {"measurement_age_s_p95", p(age, 0.95)},
                     {"tip_error_vs_gt_mask_px_p50", p(tip_err, 0.5)},
                     {"tip_error_vs_gt_mask_px_p95", p(tip_err, 0.95)},
                     {"depth_absrel_vs_gt_p50", p(depth_rel, 0.5)},
                     {"depth_absrel_vs_gt_mean", nullable(mean_finite(depth_rel))},
                     {"new_targets", log.new_targets},
                     {"udp_sent", log.udp_sent},
                     {"udp_failed", log.udp_failed},
                     {"udp_malformed", log.udp_malformed}};
  s["control"]["backend_errors"] = log.backend_errors;
  nlohmann::json inj = nlohmann::json::array();
  for (const Fault& f : c.inject) inj.push_back(to_string(f));
  s["injected_faults"] = inj;
  s["safety"]["fault"] = log.safety_fault;
  return s;
}

std::string deploy_report_markdown(const Deployment& dep, const RunLog& log,
                                   const nlohmann::json& s) {
  const DeployConfig& c = dep.config();
  auto num = [](const nlohmann::json& j) { return report_number(j); };
  const auto& P = s["perception"];
  std::ostringstream md;
  md << "# deploy report\n\n";
  if (log.stop_request != 0)
    md << "**Interrupted** (stop request " << log.stop_request
       << "): the arm was ramped to rest and stopped; the log ends there.\n\n";
  if (!log.failure.empty())
    md << "**Failed**: " << log.failure << " (the arm was stopped; the log ends there).\n\n";
  md << deploy_title(dep) << ", " << num(s["duration_s"])
     << (c.live_camera() ? " s of wall time (" : " s simulated (") << log.stop_reason
     << "), target: " << dep.target_description() << ".\n";
  if (!dep.scene_note().empty()) md << "\n" << dep.scene_note() << ".\n";
  if (c.clock == ClockKind::kSimulated)
    md << "\nSimulated clock: the loop waited for perception at every frame time, each "
          "measurement took effect one camera period after its capture; "
       << num(s["wall_time_s"]) << " s of wall time.\n";
  if (c.live_camera()) {
    md << "\nLive camera" << (dep.drives_robot() ? ", driving the arm: " : ", dry run: ")
       << P["frames_processed"] << " frames processed of " << P["camera_frames"] << " captured ("
       << P["dropped_frames"] << " dropped: newer frame arrived first), " << P["camera_errors"]
       << " camera errors.";
    if (!dep.drives_robot())
      md << " No robot was driven: the error, convergence, depth and RCM figures below are the "
            "controller's view of a nominal start pose, not a closed loop (not applicable).";
    md << "\n";
  }
  md << "\nErrors are " << s["errors_are"].get<std::string>() << ".\n\n"
     << loop_summary_markdown(s, c.target_depth_m, c.depth_lo_m, c.depth_hi_m, c.converged_px)
     << "| perception rate [Hz] (camera " << num(s["camera_rate_hz"]) << " Hz) | "
     << num(P["rate_hz"]) << " |\n"
     << "| perception latency p50 / p95 [ms] | " << num(P["latency_ms_p50"]) << " / "
     << num(P["latency_ms_p95"]) << " |\n"
     << "| segmentation / depth / frame p50 [ms] | " << num(P["segmentation_ms_p50"]) << " / "
     << num(P["depth_ms_p50"]) << " / " << num(P["grab_ms_p50"]) << " |\n"
     << "| depth network | " << P["depth_network"].get<std::string>() << " |\n"
     << "| field stop (tip entries) | " << field_stop_text(P["field_stop"]) << " |\n"
     << "| measurement age p50 / p95 [s] | " << num(P["measurement_age_s_p50"]) << " / "
     << num(P["measurement_age_s_p95"]) << " |\n"
     << "| frames processed / dropped (busy) / no tip (of which gated) | " << P["frames_processed"]
     << " / " << P["dropped_frames"] << " / " << P["no_tip_frames"] << " (" << P["gated_frames"]
     << ") |\n"
     << "| tip point vs GT-mask tip p50 / p95 [px] | " << num(P["tip_error_vs_gt_mask_px_p50"])
     << " / " << num(P["tip_error_vs_gt_mask_px_p95"]) << " |\n"
     << "| tip depth AbsRel vs GT (mean) | " << num(P["depth_absrel_vs_gt_mean"]) << " |\n"
     << "| backend errors, safety fault | " << s["control"]["backend_errors"] << ", "
     << s["safety"]["fault"].get<std::string>() << " |\n"
     << "| frames frozen / camera errors / invalid | " << P["frozen_frames"] << " / "
     << P["camera_errors"] << " / " << P["invalid_frames"] << " |\n"
     << "\nFiles: `deploy_log.csv` (per tick), `perception_log.csv` (per frame), `report.json`, "
        "`errors.png` (Fig. 7 layout), `frames.png` (first | last annotated frame: green = "
        "measured tip, red = target)"
     << (c.video_out.empty() ? "" : ", the annotated video") << ".\n";
  return md.str();
}

}  // namespace lapfov::runtime
