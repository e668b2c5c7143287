#pragma once
// The online pipeline of SPEC §9 (paper §II, Fig. 2a), shared by `deploy` and every other online
// front end. Two threads joined by latest-value buffers (robot::LatestValue):
//
//   perception thread (camera rate): FrameSource -> TipStep (mask -> gated tip -> depth in the
//     mask) -> target (view generator over a heatmap, or a fixed pixel) -> measurement buffer
//     [-> UDP packet]
//   control thread (robot rate, 125 or 500 Hz): backend state -> control::control_period (MRC
//     affine map, null-space servo, Jacobian, safety limiter) -> backend, one preallocated
//     TickRecord per tick; the tick allocates nothing.
//
// Recorded sources (video, folder, hdf5) never drive a robot: the controller runs on a
// robot::DryRobot at the logged (hdf5) or start pose and its commands are logged only.
//
//   lapfov::runtime::Deployment dep(config);   // opens the source, loads models, connects
//   const lapfov::runtime::RunLog log = dep.run(progress);
//   const nlohmann::json summary = lapfov::runtime::deploy_summary_json(dep, log);
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "lapfov/data/frame_source.hpp"
#include "lapfov/robot/backend.hpp"
#include "lapfov/runtime/deploy_config.hpp"
#include "lapfov/runtime/run_log.hpp"

namespace lapfov::runtime {

/// Per processed frame (perception thread; may allocate).
struct FrameStat {
  double t_capture_s = 0;
  /// A live camera: the frame's capture stamp on the host monotonic clock [s] and its running
  /// index among the frames the camera captured (a jump of k: k - 1 dropped); NaN / -1 otherwise.
  /// A recording: source_frame is the frame's index in it (data::SourceFrame::index).
  double host_stamp_s = NAN;
  long source_frame = -1;
  double latency_ms = 0, grab_ms = 0, seg_ms = 0, depth_ms = 0;
  bool tip_found = false;
  double tip_err_px = NAN;   ///< measured tip vs the ground-truth mask's tip point
  double depth_err_m = NAN;  ///< measured depth vs the GT depth median in the GT mask
  double gt_depth_m = NAN;
  double tip_u_px = NAN, tip_v_px = NAN, depth_m = NAN;  ///< measured
  double gt_tip_u_px = NAN, gt_tip_v_px = NAN;
  /// The target the frame's measurement carried (view generator or fixed) [px], [m].
  double target_u_px = NAN, target_v_px = NAN, target_depth_m = NAN;
  int fault = 0;  ///< FrameFault: why the frame gave no measurement beyond "no tip"
};

/// A frame the perception refused as untrustworthy (FrameStat::fault): the control thread then
/// gets an invalid measurement at once and the limiter ramps the arm to rest (hold).
enum class FrameFault : int {
  kNone = 0,
  kFrozen = 1,       ///< a live camera delivered the very same picture again
  kCameraError = 2,  ///< a live camera's grab failed (disconnected); retried each frame period
  kNonFinite = 3,    ///< the tip point or depth was not finite (or depth <= 0)
  kImplausible = 4,  ///< the tip mask covered more than TipStepOptions::max_mask_frac
};

/// A run's record. While it runs, the perception thread writes the frame fields and the control
/// thread the tick fields (ticks, late_ticks, backend_errors, stop_reason), never the other's.
struct RunLog {
  std::vector<TickRecord> ticks;
  std::vector<FrameStat> frames;
  long camera_frames = 0, missed_frames = 0, no_tip_frames = 0, gated_frames = 0;
  long new_targets = 0, udp_sent = 0, udp_failed = 0;
  long udp_malformed = 0;  ///< malformed datagrams sent by an injected udp-burst
  long late_ticks = 0, backend_errors = 0;
  long frozen_frames = 0, camera_errors = 0, invalid_frames = 0;
  /// The depth network ran beside the segmenter on a second thread (TipStep::concurrent_depth);
  /// false: after it, or no network (ground truth).
  bool depth_beside_segmenter = false;
  /// --field-stop: whether the fit ran (enough frames), and the circle it found (nullopt: none).
  bool field_stop_fitted = false;
  std::optional<planning::FieldStop> field_stop;
  /// A live camera that went away (disconnect, end of stream): the camera's reason; the run ends
  /// there (stop_reason "camera stream ended"). Empty: it did not.
  std::string camera_end;
  std::string stop_reason = "duration";
  int stop_request = 0;  ///< the RunHooks::stop value that ended the run (a signal number); 0: none
  /// A run-time failure that ended the run after a controlled stop (perception exception, robot
  /// link lost, robot clock going backwards); empty: none. The log is complete up to it.
  std::string failure;
  /// The failure is input found malformed part way through (a data::DataError in perception: a
  /// corrupt recording, a frame of another size): deploy exits 2 for it, as for bad input.
  bool failure_is_bad_input = false;
  std::string safety_fault = "none";
  double wall_s = 0;
  cv::Mat first_frame, last_frame;  ///< annotated (BGR): green = measured tip, red = target
};

/// Receives the run's records while it runs, from run()'s calling thread (never the control
/// thread): the ticks in order, each once, the frames likewise, and a flush() about every
/// RunHooks::flush_period_s and at the end. The executable writes them to disk with it, so a run
/// that is killed loses at most the last flush period.
class RunLogSink {
 public:
  virtual ~RunLogSink() = default;
  virtual void ticks(const TickRecord* first, std::size_t count) = 0;
  virtual void frames(const FrameStat* first, std::size_t count) = 0;
  virtual void flush() = 0;
};

/// What the caller of Deployment::run plugs in; everything is optional.
struct RunHooks {
  /// Called from the calling thread about every 0.1 s with the ticks done so far.
  std::function<void(long ticks_done, long ticks_total)> progress;
  /// A stop request the control thread reads once per tick (a relaxed load). Nonzero ends the
  /// run in a controlled way: zero twist ramped down at the limiter's acceleration limits, then
  /// the backend's stop (UR: stopl); the value is kept as RunLog::stop_request. A signal handler
  /// may set it: a lock-free atomic store is async-signal-safe. The caller owns it.
  const std::atomic<int>* stop = nullptr;
  RunLogSink* sink = nullptr;  ///< streamed records (may be null)
  double flush_period_s = 0.25;
  /// Called from the perception thread right after each frame is measured (before the next is
  /// grabbed), with its complete record: a front end publishes the measurement from it (the ROS
  /// node's tip, target and depth). Keep it short; an exception ends the run as a perception
  /// failure.
  std::function<void(const FrameStat&)> frame_done;
};

/// What a front end that owns the camera link and, optionally, the robot link hands to a
/// Deployment (the ROS node): the config's source must be SourceKind::kCamera, with frames from
/// `camera` instead of data::open_camera; `backend` (may be null: the config's own, a dry robot
/// for --backend sim) replaces the config's robot backend, and the scene is placed where it
/// stands at the start, as for a UR arm (its read_state must answer then). A robot::DryRobot
/// there follows the frames' poses (SourceFrame::has_pose), as in the dry run of a recording;
/// --backend udp still sends the tip packets.
struct FrontEnd {
  std::unique_ptr<data::LiveCamera> camera;
  std::unique_ptr<robot::RobotBackend> backend;
};

class Deployment {
 public:
  /// Validates `config`, opens the source, loads the models, builds the scene and the controller
  /// and connects the backend. Throws std::invalid_argument / data::DataError on bad input and
  /// std::runtime_error when a robot does not answer.
  explicit Deployment(const DeployConfig& config);
  /// The same around a front end's camera and robot link (FrontEnd). Throws
  /// std::invalid_argument when the config's source is not kCamera or `front.camera` is null.
  Deployment(const DeployConfig& config, FrontEnd front);
  ~Deployment();
  Deployment(const Deployment&) = delete;
  Deployment& operator=(const Deployment&) = delete;

  /// Runs both threads to the end of the duration or of the recording, a stop request or a
  /// failure (RunLog::failure). `progress` (may be empty) is called from the calling thread about
  /// every 0.1 s with the ticks done so far. Throws std::runtime_error when no tick ran.
  RunLog run(const std::function<void(long ticks_done, long ticks_total)>& progress = {});
  /// The same with a stop request and a streaming sink. A stop request is no error: the log of
  /// the ticks up to the stop is returned. The sink has every record even when run() throws.
  RunLog run(const RunHooks& hooks);

  const DeployConfig& config() const;
  const char* backend_name() const;
  const std::string& target_description() const;
  const std::string& scene_note() const;  ///< empty, or why the robot is not driven
  /// A robot follows the commands: false for the dry robot (a recording, a live camera without
  /// an arm, a front end's dry robot) and for the udp link (the ROS side owns the controller).
  /// What the run is, not what the configuration says: a front end brings its own arm.
  bool drives_robot() const;
  double camera_rate_hz() const;  ///< the rate the source delivers
  bool has_truth() const;         ///< errors are against the simulator's ground truth
  double period_s() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The per-frame perception CSV (perception_log.csv).
std::vector<std::string> frame_log_columns();
void frame_log_row(const FrameStat& f, std::vector<double>& row);

/// report.json of a run: the shared loop figures (loop_summary_json) plus deploy's own.
nlohmann::json deploy_summary_json(const Deployment& dep, const RunLog& log);
/// report.md of a run.
std::string deploy_report_markdown(const Deployment& dep, const RunLog& log,
                                   const nlohmann::json& summary);
/// The figure title of a run ("deploy sim/relocate, perception models, orientation mrc, 125 Hz").
std::string deploy_title(const Deployment& dep);

}  // namespace lapfov::runtime
