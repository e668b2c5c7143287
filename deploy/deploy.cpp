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

#include "deploy_options.hpp"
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

using Options = lapfov::deploy::DeployOptions;

int run(const Options& o) {
  const std::atomic<int>& stop_signal = lapfov::deploy::install_stop_signals();
  const rt::DeployConfig config = lapfov::deploy::to_deploy_config(o);
  rt::Deployment dep(config);  // sources, models and backend checked before anything is written
  std::filesystem::create_directories(o.out_dir);
  if (!o.quiet) {
    std::cerr << "deploy: source " << o.source << ", backend " << o.backend
              << (dep.drives_robot() ? "" : " (dry run: no robot driven)") << ", perception "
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
              << (dep.drives_robot() ? "" : " (dry run: closed-loop figures not applicable)")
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
  if (!log.failure.empty()) {
    const std::string what = log.failure + " (arm stopped; logs and report in " + o.out_dir + ")";
    if (log.failure_is_bad_input) throw std::invalid_argument(what);  // exit 2
    throw std::runtime_error(what);                                   // exit 1
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"deploy", kAbout},
                                         lapfov::deploy::add_deploy_options, run);
}
