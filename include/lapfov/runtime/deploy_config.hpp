#pragma once
// What a `deploy` run is made of (SPEC §9), typed: the executable parses its flags into this once
// at the CLI edge; the runtime never re-reads strings. Defaults are the product's defaults.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lapfov/control/safety.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/planning/tip_track.hpp"
#include "lapfov/runtime/fault_injection.hpp"
#include "lapfov/runtime/loop_settings.hpp"
#include "lapfov/sim/tool_script.hpp"

namespace lapfov::runtime {

enum class SourceKind { kSim, kVideo, kFolder, kHdf5, kCamera };
enum class BackendKind { kSim, kUrScript, kUdp };
enum class MaskSource { kSegmenter, kGroundTruth };  ///< `--perception models | gt`
enum class DepthSource { kModel, kGroundTruth };
enum class DepthRule { kFixed, kInterval };
/// `--clock`: what paces the loop. kWall: the control period in wall time (over --time-scale),
/// perception as fast as it goes beside it, frames it falls behind on skipped. kSimulated: the
/// control thread advances the robot clock as fast as the pipeline allows and waits, at each
/// frame time, for perception to take that frame; each measurement takes effect when the next
/// frame is taken, one camera period after its capture (a perception that just keeps up with the
/// camera). Every frame is processed (at most one per control tick) and a run is the same however
/// loaded the machine, up to a stop request or a failure: for the simulator and recordings.
enum class ClockKind { kWall, kSimulated };

SourceKind parse_source_kind(const std::string& s);
BackendKind parse_backend_kind(const std::string& s);
MaskSource parse_perception_mode(const std::string& s);
DepthSource parse_depth_source(const std::string& s);
DepthRule parse_depth_rule(const std::string& s);
ClockKind parse_clock_kind(const std::string& s);
const char* to_string(SourceKind k) noexcept;
const char* to_string(BackendKind k) noexcept;
const char* to_string(MaskSource k) noexcept;  ///< "models" | "gt"
const char* to_string(DepthSource k) noexcept;
const char* to_string(DepthRule k) noexcept;
const char* to_string(ClockKind k) noexcept;  ///< "wall" | "simulated"

/// deploy's watchdog default [s]: a CPU segmenter + depth network takes ~0.1-0.2 s per frame,
/// so the limiter's 0.2 s default would stop the arm between frames.
inline constexpr double kDeployStaleAfterS = 0.5;

/// The loop settings (LoopSettings: rate, target depth band, convergence, limits, motion script)
/// and everything else a run is made of.
struct DeployConfig : LoopSettings {
  DeployConfig();

  // camera
  SourceKind source = SourceKind::kSim;
  std::string input;  ///< file / folder of a recorded source; camera: device or pipeline
  /// A live camera's calibration (`--calibration`): its K and T_ee_cam (its dist is not used:
  /// the tip pixel is servoed as captured). Needed to drive an arm from a camera (--backend
  /// urscript); without it a camera run uses --hfov-deg and the phantom scope's hand-eye, dry.
  std::optional<data::Calibration> calibration;
  std::string sequence;          ///< hdf5: sequence name (empty: the first)
  double camera_rate_hz = 15.0;  ///< sim and folder sources
  int image_width = 320, image_height = 256;
  double hfov_deg = 70.0;
  double start_depth_m = 0.13;  ///< sim: tip depth of the start view [m]
  double insertion_m = 0.08;    ///< recorded sources: trocar this far behind the lens [m]
  unsigned seed = 3;

  // perception
  MaskSource masks = MaskSource::kSegmenter;
  DepthSource depth = DepthSource::kModel;
  std::string seg_model = "weights/seg_phantom.pt";
  std::string depth_model = "weights/robodepth_phantom.pt";
  int threads = 1;  ///< LibTorch intra-op threads
  /// The depth network after the segmenter, not beside it on a second thread
  /// (TipStepOptions::concurrent_depth): one core less for perception.
  bool sequential_depth = false;
  double tip_gate_px = 40.0;  ///< largest tip jump between processed frames; 0 = no gate
  /// The tip point of the chosen mask component: its centroid (tip masks, the shipped phantom
  /// segmenter) or its distal end (whole-instrument masks, e.g. a segmenter trained on real video).
  planning::TipRule tip_rule = planning::TipRule::kCentroid;  ///< `--tip-mode largest | distal`
  /// With the distal rule: instruments enter through the video's circular field stop, fitted on
  /// the first N frames processed (TipStepOptions::field_stop_frames); 0 = the image border.
  int field_stop_frames = 0;

  // target
  std::string heatmap;                       ///< view generator over it; empty: fixed target
  std::optional<Eigen::Vector2d> target_px;  ///< fixed target (default: the image centre)
  DepthRule depth_rule = DepthRule::kFixed;

  // control
  double duration_s = 24.0;
  double time_scale = 1.0;  ///< simulated seconds per wall second (kWall)
  ClockKind clock = ClockKind::kWall;
  control::ServoGains gains;
  control::OrientationMode orientation = control::OrientationMode::kMrc;
  control::ImageJacobian jacobian = control::ImageJacobian::kFull;

  // robot
  BackendKind backend = BackendKind::kSim;
  std::string ur_host = "127.0.0.1";
  int ur_port = 30003;
  double speedl_time_s = 0.1;
  std::string udp_host = "127.0.0.1";
  int udp_port = 5005;

  std::string video_out;      ///< annotated MJPG video; empty: none
  std::vector<Fault> inject;  ///< faults injected into the run (`--inject`; tests, fault table)

  /// A video file, image folder or HDF5 sequence.
  bool recorded() const {
    return source == SourceKind::kVideo || source == SourceKind::kFolder ||
           source == SourceKind::kHdf5;
  }
  /// A live camera (data::open_camera): frames arrive in wall time.
  bool live_camera() const { return source == SourceKind::kCamera; }
  /// Nothing drives a robot: a recording, a live camera without an arm (--backend sim: the
  /// perception alone), or the udp link (the ROS side owns the controller). A live camera with
  /// --backend urscript closes the loop on the real arm.
  bool dry_run() const {
    return recorded() || backend == BackendKind::kUdp ||
           (live_camera() && backend == BackendKind::kSim);
  }
  bool gt_depth() const {
    return masks == MaskSource::kGroundTruth || depth == DepthSource::kGroundTruth;
  }
  long ticks() const;
  /// Throws std::invalid_argument naming the flag of the first inconsistent setting.
  void validate() const;
};

}  // namespace lapfov::runtime
