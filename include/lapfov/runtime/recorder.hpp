#pragma once
// Pose-logged recording on the robot (SPEC §4 `record_sequence`, §5's RoboDepth protocol): the
// scope is driven through its trocar along core::pivot_path, stopping every ~1 mm; at each stop
// the first frame captured after the arm has settled is written with the flange pose
// interpolated at its capture time (drive mode). In follow mode nothing is commanded: the arm is
// moved by hand (UR freedrive) and every frame, or every frame after the camera has moved
// `min_step_m`, is written the same way. The file is a data::SequenceRecorder: a recording that
// is killed keeps every frame it reported written.
//
// Two threads: the control thread (robot rate) reads the state, logs the pose history, commands
// the limited twist toward the current stop and says when the arm has settled; the frame thread
// grabs frames (a rendered source is drawn from the latest robot pose), picks them and writes
// them, so no file I/O happens on the control thread.
//
//   lapfov::runtime::Recorder rec(config, *source, *backend);   // both outlive rec
//   const lapfov::runtime::RecordSummary s = rec.run(hooks);
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lapfov/control/safety.hpp"
#include "lapfov/control/ur5.hpp"
#include "lapfov/core/camera.hpp"
#include "lapfov/core/rcm.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/robot/backend.hpp"

namespace lapfov::perception {
class SegmentationModel;
}

namespace lapfov::runtime {

enum class RecordMode { kDrive, kFollow };
RecordMode parse_record_mode(const std::string& s);  ///< "drive" | "follow"
const char* to_string(RecordMode m) noexcept;

struct RecordConfig {
  RecordMode mode = RecordMode::kDrive;
  std::string out;                  ///< the sequence file to create
  std::string sequence = "rec000";  ///< its sequence name
  core::PinholeCamera camera;       ///< intrinsics and size of the frames
  std::vector<double> dist;         ///< their distortion (OpenCV order); empty = none
  /// Undistort each frame (same K) and record no distortion: RoboDepth's warping needs it.
  /// false: record the frames as captured, with `dist`.
  bool undistort = true;
  core::Mat4 T_ee_cam = core::Mat4::Identity();
  core::Vec3 p_base_trocar = core::Vec3::Zero();  ///< the scope's trocar (the RCM) [m]
  control::Ur5Model ur5;
  control::SafetyLimits limits;
  /// Drive: the path (frames = stops, step between them) and its seed.
  core::PivotPathOptions path;
  unsigned path_seed = 1;
  double move_speed_mps = 0.01;  ///< cruise speed of the flange between stops [m/s]
  double settle_m = 1e-4;        ///< a stop is reached within this position error [m]
  double settle_rad = 2e-3;      ///< ... and this rotation error [rad]
  /// A stop not reached within this (robot time), or reached with no frame written within this
  /// (wall time: a stalled camera), fails the run [s].
  double stop_timeout_s = 5.0;
  /// Follow: how long to record, and the camera travel between written frames (0 = all).
  double duration_s = 30.0;
  double min_step_m = 0.0;
  /// Also write the source's ground-truth depth and tip mask (a rendered source has them).
  bool truth = false;
  double time_scale = 1.0;  ///< simulated seconds per wall second (a backend that does not pace)
  void validate() const;    ///< throws std::invalid_argument naming the setting
};

struct RecordHooks {
  /// From the frame thread after each frame is on disk: frames written, frames planned (-1: open).
  std::function<void(int written, int planned)> frame_written;
  const std::atomic<int>* stop = nullptr;  ///< nonzero: stop the arm, close the file, return
};

struct RecordSummary {
  int frames = 0;
  double duration_s = 0;            ///< robot time from the first to the last tick [s]
  double max_rcm_error_m = 0;       ///< largest RCM error over the ticks [m]
  double max_linear_speed_mps = 0;  ///< largest commanded flange speed [m/s]
  double max_pose_gap_s = 0;    ///< largest distance of a frame stamp to the nearest pose sample
  double max_path_error_m = 0;  ///< drive: largest camera-centre error at a written frame [m]
  long ticks = 0, frames_seen = 0;
  int stop_request = 0;     ///< the RecordHooks::stop value that ended it; 0: none
  std::string stop_reason;  ///< "path done", "duration", "stop request"
};

class Recorder {
 public:
  /// `source` and `backend` (and `tool_segmenter`) must outlive the recorder; the backend should
  /// stand at the start pose. With a `tool_segmenter` (a whole-instrument segmenter, e.g.
  /// weights/seg_tool_phantom.pt) each written frame also gets its mask as /tool_mask (0/255),
  /// which train_robodepth's instrument weighting needs. Throws std::invalid_argument on a bad
  /// config, data::DataError when the file cannot be made.
  Recorder(const RecordConfig& config, data::FrameSource& source, robot::RobotBackend& backend,
           const perception::SegmentationModel* tool_segmenter = nullptr);
  ~Recorder();
  /// Runs to the end of the path (drive), of the duration (follow) or a stop request; the arm is
  /// brought to rest and the file closed in every case. Throws std::runtime_error on a failure
  /// (robot link, a stop not reached, the limiter's fault, the source failing), after the same
  /// controlled stop; the frames written so far stay in the file.
  RecordSummary run(const RecordHooks& hooks = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The flange pose at robot time `t_s` from a pose history sorted by time: geodesic interpolation
/// between the two samples around it, the nearest end sample outside. `gap_s` (optional): the
/// distance of `t_s` to the nearest sample.
core::Mat4 interpolate_pose(const double* times, const core::Mat4* poses, std::size_t n, double t_s,
                            double* gap_s = nullptr) noexcept;

}  // namespace lapfov::runtime
