// deploy: automated laparoscope FOV control, closed loop (SPEC §9). A thin CLI over
// lapfov::runtime::Deployment (the perception and control threads, the sources and backends, the
// report): parses the flags into a typed DeployConfig once, runs, and writes
// <out>/deploy_log.csv (per tick), perception_log.csv (per frame), report.json, report.md,
// errors.png (paper Fig. 7) and frames.png, optionally an annotated MJPG video.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/plot.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/runtime/deployment.hpp"
#include "servo_report.hpp"

namespace rt = lapfov::runtime;

namespace {

constexpr char kAbout[] = R"(deploy: automated laparoscope FOV control, closed loop (SPEC §9).
Perception thread (camera rate) + control thread (robot rate) joined by latest-value
buffers; safety limiter always between controller and robot. All units SI (m, rad, s)
unless a flag says deg/px. Writes <out>/deploy_log.csv, report.json, report.md, errors.png.)";

struct Options : lapfov::deploy::ServoOptions {
  // The loop settings both executables share start at deploy's defaults, which DeployConfig
  // defines (the phantom's motion script, the watchdog that covers the CPU perception latency).
  Options() { static_cast<rt::LoopSettings&>(*this) = c; }
  rt::DeployConfig c;  // the fields the flags set directly
  std::string source = "sim", backend = "sim", perception = "models", depth_source = "model";
  std::string motion = "relocate", depth_rule = "fixed", tip_mode = "largest";
  std::string out_dir = "out/deploy";
  std::string calibration;
  std::vector<double> target_px;
  std::vector<std::string> inject;
  bool quiet = false;
};

rt::DeployConfig to_config(const Options& o) {
  rt::DeployConfig c = o.c;
  c.source = rt::parse_source_kind(o.source);
  c.backend = rt::parse_backend_kind(o.backend);
  c.masks = rt::parse_perception_mode(o.perception);
  c.depth = rt::parse_depth_source(o.depth_source);
  c.depth_rule = rt::parse_depth_rule(o.depth_rule);
  c.tip_rule = lapfov::planning::parse_tip_rule(o.tip_mode);
  static_cast<rt::LoopSettings&>(c) = o;
  c.script.motion = lapfov::sim::parse_tool_motion(o.motion);
  if (!o.target_px.empty()) {
    if (o.target_px.size() != 2) throw std::invalid_argument("--target-px needs 2 values (u v)");
    c.target_px = Eigen::Vector2d(o.target_px[0], o.target_px[1]);
  }
  lapfov::control::ServoModel m;
  lapfov::deploy::apply_servo_options(o, m);
  c.gains = m.gains;
  c.orientation = m.orientation;
  c.jacobian = m.jacobian;
  for (const std::string& spec : o.inject) c.inject.push_back(rt::parse_fault(spec));
  if (!o.calibration.empty()) c.calibration = lapfov::data::read_calibration_yaml(o.calibration);
  return c;
}

// The per-tick and per-frame CSV logs, streamed while the run goes (Deployment::run's sink).
class CsvLogs final : public rt::RunLogSink {
 public:
  explicit CsvLogs(const std::string& dir)
      : ticks_(dir + "/deploy_log.csv", rt::tick_log_columns(true)),
        frames_(dir + "/perception_log.csv", rt::frame_log_columns()) {}
  void ticks(const rt::TickRecord* first, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) {
      rt::tick_log_row(first[i], true, row_);
      ticks_.row(row_);
    }
  }
  void frames(const rt::FrameStat* first, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) {
      rt::frame_log_row(first[i], row_);
      frames_.row(row_);
    }
  }
  void flush() override {
    ticks_.flush();
    frames_.flush();
  }

 private:
  lapfov::app::CsvWriter ticks_, frames_;
  std::vector<double> row_;
};

void write_figure(const std::string& path, const rt::Deployment& dep, const rt::RunLog& log) {
  const rt::DeployConfig& c = dep.config();
  lapfov::deploy::ErrorTrace trace;
  const std::size_t decimate = static_cast<std::size_t>(std::max(1, c.rate_hz / 50));
  for (std::size_t k = 0; k < log.ticks.size(); k += decimate) {
    const rt::TickRecord& r = log.ticks[k];
    trace.push(r.t, r.err_px.x(), r.err_px.y(), r.depth_err, r.mis_deg, r.rcm);
  }
  lapfov::app::save_plot(
      lapfov::deploy::error_figure(rt::deploy_title(dep), trace, c.depth_lo_m - c.target_depth_m,
                                   c.depth_hi_m - c.target_depth_m),
      path);
}

int run(const Options& o) {
  const std::atomic<int>& stop_signal = lapfov::deploy::install_stop_signals();
  const rt::DeployConfig config = to_config(o);
  rt::Deployment dep(config);  // sources, models and backend checked before anything is written
  std::filesystem::create_directories(o.out_dir);
  if (!o.quiet) {
    std::cerr << "deploy: source " << o.source << ", backend " << o.backend
              << (config.dry_run() ? " (dry run: no robot driven)" : "") << ", perception "
              << o.perception
              << (config.masks == rt::MaskSource::kSegmenter && config.gt_depth() ? " (GT depth)"
                                                                                  : "")
              << ", target " << dep.target_description() << ", " << config.duration_s << " s at "
              << config.rate_hz << " Hz";
    if (!dep.scene_note().empty()) std::cerr << " (" << dep.scene_note() << ")";
    std::cerr << "\n";
  }
  lapfov::core::Progress progress(config.ticks(), "deploy " + o.source + "/" + o.perception,
                                  "ticks", std::cerr, o.quiet ? 1e9 : 2.0);
  long shown = 0;
  CsvLogs logs(o.out_dir);
  rt::RunHooks hooks;
  hooks.progress = [&](long done, long) {
    progress.advance(done - shown);
    shown = done;
  };
  hooks.stop = &stop_signal;
  hooks.sink = &logs;
  const rt::RunLog log = dep.run(hooks);
  if (!o.quiet) progress.finish();

  const nlohmann::json summary = rt::deploy_summary_json(dep, log);
  std::ofstream(o.out_dir + "/report.json") << summary.dump(2) << "\n";
  std::ofstream(o.out_dir + "/report.md") << rt::deploy_report_markdown(dep, log, summary);
  write_figure(o.out_dir + "/errors.png", dep, log);
  if (!log.first_frame.empty()) {
    cv::Mat both;
    cv::hconcat(log.first_frame, log.last_frame, both);
    cv::imwrite(o.out_dir + "/frames.png", both);
  }
  if (!o.quiet)
    std::cout << "deploy: final " << rt::report_number(summary["final_error_px"]) << " px, depth "
              << rt::report_number(summary["final_depth_m"]) << " m, max RCM "
              << summary["max_rcm_error_m"].get<double>() * 1e3 << " mm, misorientation max "
              << rt::report_number(summary["misorientation_max_deg"]) << " deg, perception "
              << summary["perception"]["rate_hz"].get<double>() << " Hz"
              << (config.dry_run() ? " (dry run: closed-loop figures not applicable)" : "")
              << " -> " << o.out_dir << "\n";
  if (config.live_camera() && !o.quiet)
    std::cout << "deploy: live camera, dry run (no robot driven): "
              << summary["perception"]["frames_processed"] << " frames processed of "
              << log.camera_frames << " captured, " << log.missed_frames << " dropped, "
              << log.camera_errors << " camera errors, " << log.wall_s << " s wall time\n";
  if (!log.camera_end.empty())
    std::cerr << "deploy: camera stream ended after " << log.ticks.size() * dep.period_s() << " s ("
              << log.camera_end << "): run ended, logs and report in " << o.out_dir << "\n";
  if (log.stop_request != 0) {
    std::cerr << "deploy: stopped by " << (log.stop_request == SIGINT ? "SIGINT" : "SIGTERM")
              << ": arm at rest, logs and report in " << o.out_dir << "\n";
    return 128 + log.stop_request;  // 130 / 143, as the shell reports a signal
  }
  if (!log.failure.empty())
    throw std::runtime_error(log.failure + " (arm stopped; logs and report in " + o.out_dir + ")");
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  rt::DeployConfig& c = o.c;
  app.add_option("--source", o.source,
                 "camera: sim (rendered phantom, closed loop) | video | folder | hdf5 (recorded: "
                 "the robot is not driven) | camera (live, --duration s of wall time; dry run)");
  app.add_option("--input", c.input,
                 "video file / image folder / HDF5 sequence file; camera: device index, "
                 "/dev/videoN or GStreamer pipeline");
  app.add_option("--calibration", o.calibration,
                 "camera: calibration YAML (K, dist, T_ee_cam; docs/formats.md), needed with "
                 "--backend urscript");
  app.add_option("--sequence", c.sequence, "hdf5: sequence name (default: the first)");
  app.add_option("--backend", o.backend,
                 "robot: sim (UR5 kinematics) | urscript (UR real-time interface) | udp (send "
                 "measurements to a ROS-side controller; robot not driven)");
  app.add_option(
      "--perception", o.perception,
      "models (segmenter + RoboDepth) | gt (ground-truth tip mask and depth: sim, hdf5)");
  app.add_option("--seg-model", c.seg_model, "segmenter TorchScript (+ .json card)");
  app.add_option("--depth-model", c.depth_model, "depth TorchScript (+ .json card)");
  app.add_option("--threads", c.threads, "LibTorch intra-op threads");
  app.add_option("--depth-source", o.depth_source,
                 "with --perception models: model (RoboDepth) | gt (segmenter tip, ground-truth "
                 "depth map: sim, hdf5)");
  app.add_option("--tip-gate", c.tip_gate_px,
                 "tip tracking gate [px]: use the mask component nearest the last tip if within "
                 "this distance (else reject the frame); 0 = largest component every frame");
  app.add_option("--tip-mode", o.tip_mode,
                 "tip point of the mask component, as build_heatmap --tip-mode: largest (its "
                 "centroid: tip masks) | distal (its far end from where it enters the image: "
                 "whole-instrument masks)");
  app.add_option("--motion", o.motion, "sim tool script: static|relocate|spiral");
  app.add_option("--duration", c.duration_s, "simulated/control time [s]");
  app.add_option("--camera-rate", c.camera_rate_hz, "camera frame rate [Hz] (sim, folder)");
  app.add_option("--time-scale", c.time_scale,
                 "simulated seconds per wall second (sim backend); < 1 gives perception more "
                 "wall time per simulated second");
  app.add_option("--seed", c.seed, "scene and noise seed");
  app.add_option("--out", o.out_dir, "output directory");
  app.add_option("--video", c.video_out, "annotated MJPG video (.avi) to write; empty = none");
  app.add_flag("--quiet", o.quiet, "no progress output");
  app.add_option("--inject", o.inject,
                 "fault to inject, KIND@TIME[:DURATION] [s of robot time] (repeatable): "
                 "camera-freeze | camera-disconnect | perception-exception | nan-tip | inf-depth "
                 "| segment-all | link-drop | clock-back (DURATION = the jump) | protective-stop "
                 "| udp-burst (--backend udp); "
                 "docs/deploy.md");
  app.add_option("--image-width", c.image_width, "sim camera width [px]");
  app.add_option("--image-height", c.image_height, "sim camera height [px]");
  app.add_option("--hfov-deg", c.hfov_deg, "horizontal field of view [deg] (sim, video, folder)");
  app.add_option("--start-depth", c.start_depth_m, "sim: tip depth of the start view [m]");
  app.add_option("--insertion", c.insertion_m,
                 "recorded sources: trocar distance behind the lens [m]");
  app.add_option("--heatmap", c.heatmap,
                 "heatmap HDF5 (build_heatmap): targets from the view generator");
  app.add_option("--target-px", o.target_px, "fixed target pixel u v [px] (default: image centre)")
      ->expected(2);
  app.add_option("--depth-rule", o.depth_rule,
                 "fixed (servo to --target-depth) | interval (no depth error inside [lo, hi])");
  lapfov::deploy::add_servo_options(app, o);
  lapfov::deploy::add_ur_options(app, c.ur_host, c.ur_port, c.speedl_time_s);
  app.add_option("--udp-host", c.udp_host, "udp: controller IPv4 address");
  app.add_option("--udp-port", c.udp_port, "udp: controller port");
  lapfov::app::mark_paths(
      app, lapfov::app::PathRole::kRead,
      {"--calibration", "--input", "--seg-model", "--depth-model", "--heatmap"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out", "--video"});
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"deploy", kAbout}, add_options, run);
}
