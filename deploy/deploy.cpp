// deploy: the closed loop of SPEC §9 (paper §II, Fig. 2a). Two threads joined by latest-value
// buffers (lapfov::robot::LatestValue):
//
//   perception thread (camera rate): frame (rendered from the robot's current camera pose, or read
//     from a video / image folder / HDF5 sequence) -> tip mask (segmenter or ground truth) -> tip
//     point -> tip depth (median of the depth map inside the mask) -> target (view generator over
//     a heatmap, or a fixed pixel) -> measurement buffer [-> UDP packet]
//   control thread (robot rate, 125 or 500 Hz): robot state -> MRC affine map of the reference
//     plane -> null-space servo tick -> safety limiter (always) -> backend (speedl), one
//     preallocated log record per tick; the tick allocates nothing.
//
// Backends: sim (UR5 kinematics through a fixed trocar; default), urscript (UR real-time
// interface), udp (measurements to a ROS-side controller; the robot is not driven from here).
// Recorded sources (video, folder, hdf5) never drive a robot: the controller runs "dry" on the
// logged (hdf5) or start pose and its commands are logged only.
//
// Writes <out>/deploy_log.csv (per tick, the servo_sim columns + perception columns),
// <out>/report.json, <out>/report.md, <out>/errors.png (paper Fig. 7), optionally an annotated
// MJPG video.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/plot.hpp"
#include "lapfov/control/orientation.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/control/ur5.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/core/rcm.hpp"
#include "lapfov/data/heatmap_io.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/perception/tip.hpp"
#include "lapfov/planning/view_generator.hpp"
#include "lapfov/robot/latest_value.hpp"
#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/robot/udp_bridge.hpp"
#include "lapfov/robot/ur_realtime.hpp"
#include "lapfov/sim/renderer.hpp"
#include "lapfov/sim/scenario.hpp"
#include "lapfov/sim/scene.hpp"
#include "servo_report.hpp"

namespace ctl = lapfov::control;
namespace core = lapfov::core;
namespace rb = lapfov::robot;
namespace sim = lapfov::sim;
namespace per = lapfov::perception;
namespace fs = std::filesystem;
using core::Mat3;
using core::Mat4;
using core::Vec3;
using core::Vec6;
using Vec2 = Eigen::Vector2d;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Options : lapfov::deploy::ServoOptions {
  // Gains, target band and safety as servo_sim (ServoOptions); deploy's own motion scripts move
  // the tool on the phantom (metres), and its watchdog covers the CPU perception latency.
  Options() {
    relocate_period_s = 8.0;
    relocate_step_m = 0.02;
    spiral_radius_m = 0.025;
    spiral_turns = 1.0;
    spiral_hold_s = 4.0;
    stale_after_s = 0.5;
  }
  std::string source = "sim";  // sim|video|folder|hdf5
  std::string input;           // file/folder for recorded sources
  std::string sequence;        // hdf5: sequence name (default: the first)
  std::string backend = "sim";
  std::string perception = "models";
  std::string seg_model = "weights/seg_phantom.pt";
  std::string depth_model = "weights/robodepth_phantom.pt";
  int torch_threads = 1;
  double tip_gate_px = 40.0;
  std::string depth_source = "model";
  std::string motion = "relocate";
  double duration_s = 24.0;
  double camera_rate_hz = 15.0;
  double time_scale = 1.0;
  unsigned seed = 3;
  std::string out_dir = "out/deploy";
  std::string video_out;
  bool quiet = false;
  // scene
  int image_width = 320, image_height = 256;
  double hfov_deg = 70.0;
  double start_depth_m = 0.13;
  double insertion_m = 0.08;  // recorded sources: trocar this far behind the lens at start
  // target
  std::string heatmap;
  std::vector<double> target_px;  // empty: image centre
  std::string depth_rule = "fixed";
  // urscript / udp
  std::string ur_host = "127.0.0.1";
  int ur_port = 30003;
  double speedl_time_s = 0.1;
  std::string udp_host = "127.0.0.1";
  int udp_port = 5005;

  bool recorded() const { return source != "sim"; }
  void validate() const {
    auto one_of = [](const std::string& v, std::initializer_list<const char*> xs) {
      for (const char* x : xs)
        if (v == x) return true;
      return false;
    };
    if (!one_of(source, {"sim", "video", "folder", "hdf5"}))
      throw std::invalid_argument("--source must be sim|video|folder|hdf5");
    if (recorded() && input.empty())
      throw std::invalid_argument("--source " + source + " needs --input");
    if (!one_of(backend, {"sim", "urscript", "udp"}))
      throw std::invalid_argument("--backend must be sim|urscript|udp");
    if (recorded() && backend == "urscript")
      throw std::invalid_argument(
          "--backend urscript with a recorded --source: a recording must never drive a robot");
    if (!one_of(perception, {"gt", "models"}))
      throw std::invalid_argument("--perception must be gt|models");
    if (!one_of(depth_source, {"model", "gt"}))
      throw std::invalid_argument("--depth-source must be model|gt");
    if ((perception == "gt" || depth_source == "gt") && (source == "video" || source == "folder"))
      throw std::invalid_argument("--perception gt needs ground truth: --source sim or hdf5");
    if (!one_of(motion, {"static", "relocate", "spiral"}))
      throw std::invalid_argument("--motion must be static|relocate|spiral");
    if (rate_hz != 125 && rate_hz != 500) throw std::invalid_argument("--rate must be 125 or 500");
    // Every tick's record is kept in memory (the tick must not allocate or do IO): cap the run.
    if (!(duration_s > 0.0 && duration_s * rate_hz <= 150000.0))
      throw std::invalid_argument(
          "--duration must be > 0 and at most 150000 ticks (1200 s at 125 Hz, 300 s at 500 Hz)");
    if (!(camera_rate_hz > 0.0 && camera_rate_hz <= 120.0))
      throw std::invalid_argument("--camera-rate must be in (0, 120] Hz");
    if (!(time_scale > 0.0 && time_scale <= 4.0))
      throw std::invalid_argument("--time-scale must be in (0, 4]");
    if (torch_threads < 1) throw std::invalid_argument("--torch-threads must be >= 1");
    if (!(tip_gate_px >= 0.0)) throw std::invalid_argument("--tip-gate must be >= 0");
    if (image_width < 32 || image_height < 32) throw std::invalid_argument("image too small");
    if (!(hfov_deg > 10.0 && hfov_deg < 150.0)) throw std::invalid_argument("--hfov-deg range");
    if (!(start_depth_m >= 0.04 && start_depth_m <= 0.2))
      throw std::invalid_argument("--start-depth must be in [0.04, 0.2] m");
    if (!target_px.empty() && target_px.size() != 2)
      throw std::invalid_argument("--target-px needs 2 values (u v)");
    if (!(depth_lo_m > 0 && depth_lo_m <= target_depth_m && target_depth_m <= depth_hi_m))
      throw std::invalid_argument("need 0 < --depth-lo <= --target-depth <= --depth-hi");
    if (!one_of(depth_rule, {"fixed", "interval"}))
      throw std::invalid_argument("--depth-rule must be fixed|interval");
    if (K_s.size() != 4) throw std::invalid_argument("--ks needs 4 values");
    if (K_r.size() != 2) throw std::invalid_argument("--kr needs 2 values");
    if (!(stale_after_s > 0)) throw std::invalid_argument("--stale-after must be > 0");
  }
};

// ------------------------------------------------------------------ simulated scene

/// The phantom scene of the `sim` source: phantom, the instrument entering through its own
/// trocar, the scope's trocar and start view, and the UR5 start configuration.
struct SimScene {
  sim::Phantom phantom;
  sim::ToolState tool0;
  Vec3 tool_trocar = Vec3::Zero();
  Vec3 scope_trocar = Vec3::Zero();
  Mat4 T_base_cam0 = Mat4::Identity();
  Vec6 q0 = Vec6::Zero();
  Eigen::Vector2d tip_xy0 = Eigen::Vector2d::Zero();  // phantom-local
  std::uint64_t phantom_seed = 0;                     // same seed = same surface
};

/// Scripted instrument motion on the phantom surface (static | relocate | spiral). The tip moves
/// in the phantom's x-y plane, hovering over the surface; the shaft pivots about its own trocar;
/// the jaws open and close slowly.
struct ToolScript {
  const SimScene* scene = nullptr;
  const Options* o = nullptr;
  double duration_s = 0.0;

  Eigen::Vector2d offset(double t) const {
    if (o->motion == "static") return Eigen::Vector2d::Zero();
    if (o->motion == "relocate") {
      static const double kOffsets[][2] = {
          {0.8, 0.5}, {0.0, -1.0}, {-0.9, 0.3}, {-0.3, -0.8}, {0.6, -0.5}};
      const int seg = static_cast<int>(t / o->relocate_period_s);
      if (seg == 0) return Eigen::Vector2d::Zero();  // the start view is already off target
      const double* off = kOffsets[(seg - 1) % 5];
      return o->relocate_step_m * Eigen::Vector2d(off[0], off[1]);
    }
    const double T = std::max(1e-6, duration_s - 2.0 * o->spiral_hold_s);
    const double s = std::clamp((t - o->spiral_hold_s) / T, 0.0, 1.0);
    const double ang = 2.0 * kPi * o->spiral_turns * s;
    return o->spiral_radius_m * s * Eigen::Vector2d(std::cos(ang), std::sin(ang));
  }

  sim::ToolState at(double t) const {
    sim::ToolState tool = scene->tool0;
    const Eigen::Vector2d xy = scene->tip_xy0 + offset(t);
    Vec3 S, n;
    scene->phantom.surface_at(xy.x(), xy.y(), &S, &n);
    const Vec3 a = (S - scene->tool_trocar).normalized();
    // Jaws pointing into the tissue need room: lift by their projected length (as random_tool_on).
    const double hover = tool.geometry.jaw_length_m * std::max(0.0, -a.dot(n)) + 0.004;
    tool.tip_base = S + hover * n;
    tool.axis_base = (tool.tip_base - scene->tool_trocar).normalized();
    tool.jaw_angle_rad = 0.35 + 0.25 * std::sin(0.7 * t);
    return tool;
  }
};

/// The 3-D point the truth columns track: on the axis 3.5 mm past the jaw pivot, near the
/// centroid of the visible metal (clevis behind the pivot, jaws ahead), which is what the tip
/// mask's centre of mass measures.
Vec3 tool_reference_point(const sim::ToolState& tool) {
  return tool.tip_base + 0.0035 * tool.axis_base;
}

SimScene make_sim_scene(const Options& o, const Mat4& T_ee_cam, const ctl::Ur5Model& ur5) {
  const double hfov = o.hfov_deg * kDeg;
  const core::PinholeCamera cam =
      core::PinholeCamera::from_hfov(o.image_width, o.image_height, hfov);
  for (int attempt = 0; attempt < 40; ++attempt) {
    std::mt19937_64 rng(o.seed * 7919ull + attempt);
    SimScene sc;
    sim::PhantomOptions po;
    po.T_base_phantom = sim::default_T_base_phantom(rng);
    po.texture_px = 1024;
    sc.phantom_seed = rng();
    sc.phantom = sim::make_phantom(po, sc.phantom_seed);
    sc.tool0 = sim::random_tool_on(sc.phantom, rng, 0.015);
    sc.tool_trocar = sc.tool0.tip_base - 0.15 * sc.tool0.axis_base;
    const Vec3 local =
        core::transform_point(core::inverse(sc.phantom.T_base_phantom), sc.tool0.tip_base);
    sc.tip_xy0 = local.head<2>();
    sc.T_base_cam0 = sim::random_view_of(sc.tool0, sc.phantom, o.start_depth_m, o.start_depth_m,
                                         hfov, rng, &sc.scope_trocar);
    // The tip must start inside the image (away from the field stop) and the arm must reach.
    const Vec3 p =
        core::transform_point(core::inverse(sc.T_base_cam0), tool_reference_point(sc.tool0));
    const auto px = cam.project(p);
    if (!px || !cam.in_image(*px, 0.2 * o.image_height)) continue;
    const Mat4 T_base_ee0 = sc.T_base_cam0 * core::inverse(T_ee_cam);
    for (const Vec6& seed :
         {Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0), Vec6(0.0, -1.6, 1.9, -1.9, -1.57, 0.0),
          Vec6(0.5, -1.3, 1.6, -1.9, -1.57, 0.0), Vec6(-0.5, -1.3, 1.6, -1.9, -1.57, 0.0)}) {
      const ctl::IkResult ik = ctl::ur5_inverse_numeric(ur5, T_base_ee0, seed, 500);
      if (ik.converged && ctl::within_position_limits(ur5.limits, ik.q_rad)) {
        sc.q0 = ik.q_rad;
        return sc;
      }
    }
  }
  throw std::runtime_error("no reachable start view of the phantom for seed " +
                           std::to_string(o.seed) + " (try another --seed)");
}

// ------------------------------------------------------------------ frame sources

struct Frame {
  cv::Mat rgb;            // CV_8UC3 RGB
  cv::Mat gt_depth;       // CV_32F [m] (sim, hdf5 with depth)
  cv::Mat gt_tip_mask;    // CV_8U (sim, hdf5 with masks)
  bool has_pose = false;  // hdf5: the logged flange pose of the frame
  Mat4 T_base_ee = Mat4::Identity();
  double true_depth_m = NAN;  // sim: depth of the tool reference point
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Next frame for robot time t and flange pose T_base_ee; false at the end of a recording.
  virtual bool grab(double t_s, const Mat4& T_base_ee, Frame& out) = 0;
  virtual double nominal_rate_hz() const = 0;
};

class SimSource final : public FrameSource {
 public:
  SimSource(const SimScene& scene, const ToolScript& script, const core::PinholeCamera& cam,
            const Mat4& T_ee_cam, double rate_hz, unsigned seed)
      : scene_(scene),
        script_(script),
        T_ee_cam_(T_ee_cam),
        rate_(rate_hz),
        seed_(seed),
        renderer_([&] {
          sim::RenderOptions ro;
          ro.camera = cam;
          return ro;
        }()) {}
  bool grab(double t_s, const Mat4& T_base_ee, Frame& f) override {
    const sim::ToolState tool = script_.at(t_s);
    const Mat4 T_base_cam = T_base_ee * T_ee_cam_;
    const Vec3 p = core::transform_point(core::inverse(T_base_cam), tool_reference_point(tool));
    // A camera's auto-exposure keeps the tissue near the tip at a pleasant brightness.
    renderer_.mutable_options().exposure = sim::auto_exposure_for(std::clamp(p.z(), 0.03, 0.2));
    renderer_.render(scene_.phantom, &tool, T_base_cam, seed_ * 100003ull + frame_++, out_);
    f.rgb = out_.image;
    f.gt_depth = out_.depth;
    f.gt_tip_mask = out_.tip_mask;
    f.true_depth_m = p.z();
    return true;
  }
  double nominal_rate_hz() const override { return rate_; }

 private:
  const SimScene& scene_;
  ToolScript script_;
  Mat4 T_ee_cam_;
  double rate_;
  unsigned seed_;
  std::uint64_t frame_ = 0;
  sim::Renderer renderer_;
  sim::RenderOutput out_;
};

/// Points fd 2 at /dev/null for its lifetime (decoder chatter while probing a file).
class QuietStderr {
 public:
  QuietStderr() : saved_(::dup(2)) {
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
      std::fflush(stderr);
      ::dup2(null_fd, 2);
      ::close(null_fd);
    }
  }
  ~QuietStderr() {
    if (saved_ >= 0) {
      std::fflush(stderr);
      ::dup2(saved_, 2);
      ::close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_;
};

class VideoSource final : public FrameSource {
 public:
  explicit VideoSource(const std::string& path) {
    if (!fs::exists(path)) throw std::invalid_argument("--input " + path + ": no such file");
    // The decoder's own warnings would break the one-line error contract: errors are ours.
    const auto level = cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    bool ok;
    {
      QuietStderr quiet;  // FFmpeg logs straight to fd 2
      cap_.open(path, cv::CAP_FFMPEG);
      ok = cap_.isOpened() && cap_.read(first_) && !first_.empty();
    }
    cv::utils::logging::setLogLevel(level);
    if (!ok)
      throw std::invalid_argument("--input " + path + ": cannot read a frame (not a video?)");
    const double fps = cap_.get(cv::CAP_PROP_FPS);
    fps_ = std::isfinite(fps) && fps > 1.0 ? fps : 25.0;
  }
  cv::Size size() const { return first_.size(); }
  bool grab(double, const Mat4&, Frame& f) override {
    cv::Mat bgr;
    if (!first_.empty()) {
      bgr = first_;
      first_ = cv::Mat();
    } else if (!cap_.read(bgr) || bgr.empty()) {
      return false;
    }
    cv::cvtColor(bgr, f.rgb, cv::COLOR_BGR2RGB);
    return true;
  }
  double nominal_rate_hz() const override { return fps_; }

 private:
  cv::VideoCapture cap_;
  cv::Mat first_;
  double fps_ = 25.0;
};

class FolderSource final : public FrameSource {
 public:
  FolderSource(const std::string& dir, double rate_hz) : rate_(rate_hz) {
    if (!fs::is_directory(dir)) throw std::invalid_argument("--input " + dir + ": not a folder");
    for (const auto& e : fs::directory_iterator(dir)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp")
        files_.push_back(e.path().string());
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) throw std::invalid_argument("--input " + dir + ": no images in it");
    const cv::Mat first = cv::imread(files_[0], cv::IMREAD_COLOR);
    if (first.empty()) throw std::invalid_argument("cannot read image " + files_[0]);
    size_ = first.size();
  }
  cv::Size size() const { return size_; }
  bool grab(double, const Mat4&, Frame& f) override {
    if (next_ >= files_.size()) return false;
    const cv::Mat bgr = cv::imread(files_[next_], cv::IMREAD_COLOR);
    if (bgr.empty() || bgr.size() != size_)
      throw std::runtime_error("cannot read image " + files_[next_] + " (or its size differs)");
    ++next_;
    cv::cvtColor(bgr, f.rgb, cv::COLOR_BGR2RGB);
    return true;
  }
  double nominal_rate_hz() const override { return rate_; }

 private:
  std::vector<std::string> files_;
  std::size_t next_ = 0;
  double rate_;
  cv::Size size_;
};

class Hdf5Source final : public FrameSource {
 public:
  Hdf5Source(const std::string& path, const std::string& name) {
    if (!fs::exists(path)) throw std::invalid_argument("--input " + path + ": no such file");
    file_ = std::make_unique<lapfov::data::SequenceFile>(path);
    if (file_->names().empty()) throw std::invalid_argument(path + ": no sequences");
    name_ = name.empty() ? file_->names().front() : name;
    meta_ = file_->meta(name_);
    const auto& ts = file_->timestamps(name_);
    rate_ =
        ts.size() > 1 && ts.back() > ts.front() ? (ts.size() - 1) / (ts.back() - ts.front()) : 10.0;
  }
  const lapfov::data::SequenceMeta& meta() const { return meta_; }
  Mat4 first_pose() const { return file_->poses(name_).front(); }
  bool grab(double, const Mat4&, Frame& f) override {
    if (next_ >= meta_.num_frames) return false;
    lapfov::data::Frame fr = file_->read_frame(name_, next_++);
    f.rgb = fr.image;
    f.gt_depth = fr.depth;
    f.gt_tip_mask = fr.tip_mask;
    f.has_pose = true;
    f.T_base_ee = fr.T_base_ee;
    return true;
  }
  double nominal_rate_hz() const override { return rate_; }

 private:
  std::unique_ptr<lapfov::data::SequenceFile> file_;
  std::string name_;
  lapfov::data::SequenceMeta meta_;
  int next_ = 0;
  double rate_ = 10.0;
};

/// The backend of recorded sources and of `udp`: the robot is not driven from here. It reports
/// the pose it is given (the frame's logged pose, or the start pose) and discards commands.
class DryRobot final : public rb::RobotBackend {
 public:
  DryRobot(const Mat4& T_base_ee, double period_s) : T_(T_base_ee), period_(period_s) {}
  const char* name() const noexcept override { return "dry"; }
  rb::BackendStatus read_state(rb::RobotState& s) noexcept override {
    s.time_s = t_;
    s.T_base_ee = T_;
    return rb::BackendStatus::kOk;
  }
  rb::BackendStatus command_twist(const Vec6&) noexcept override {
    t_ += period_;
    return rb::BackendStatus::kOk;
  }
  void stop() noexcept override {}
  bool paces_itself() const noexcept override { return false; }
  double period_s() const noexcept override { return period_; }
  void set_pose(const Mat4& T) noexcept { T_ = T; }

 private:
  Mat4 T_;
  double t_ = 0.0, period_;
};

// ------------------------------------------------------------------ the two threads

struct RobotSnapshot {
  double time_s = -1.0;
  Mat4 T_base_ee = Mat4::Identity();
};

struct Measurement {
  std::uint64_t frame = 0;
  double t_capture_s = -1e9;  // robot clock of the pose the frame was taken at
  Vec2 tip_px = Vec2::Zero();
  double depth_m = 0.1;
  Vec2 target_px = Vec2::Zero();
  double target_depth_m = 0.1;
  bool new_target = false;
  bool has_pose = false;
  Mat4 T_base_ee = Mat4::Identity();
};

/// Per processed frame (perception thread; may allocate).
struct FrameStat {
  double t_capture_s = 0;
  double latency_ms = 0, grab_ms = 0, seg_ms = 0, depth_ms = 0;
  bool tip_found = false;
  double tip_err_px = NAN;   // measured tip vs the ground-truth mask's tip point
  double depth_err_m = NAN;  // measured depth vs the GT depth median in the GT mask
  double gt_depth_m = NAN;
  double tip_u_px = NAN, tip_v_px = NAN, depth_m = NAN;  // measured
  double gt_tip_u_px = NAN, gt_tip_v_px = NAN;
};

/// One control tick (preallocated; the tick writes by index).
struct TickRecord {
  double t = 0;
  Mat4 T_base_ee = Mat4::Identity(), T_base_cam = Mat4::Identity();
  Vec3 tip_base = Vec3::Constant(NAN);
  Vec2 meas_px = Vec2::Zero();
  double meas_depth = 0, age = 0;
  Vec2 true_px = Vec2::Constant(NAN);
  double true_depth = NAN;
  Vec2 target_px = Vec2::Zero();
  double target_depth = 0;
  Vec6 cmd = Vec6::Zero(), req = Vec6::Zero();
  Vec2 err_px = Vec2::Zero();
  double depth_err = 0, mis_deg = NAN, theta_deg = 0, rcm = 0, V = 0;
  int servo_status = 0, safety_state = 0, backend_status = 0;
  std::uint32_t flags = 0;
  Vec6 q = Vec6::Zero();
  double tick_us = 0;
  std::uint64_t frame = 0;
  bool late = false;
};

struct Shared {
  rb::LatestValue<RobotSnapshot> robot_state;
  rb::LatestValue<Measurement> measurement;
  std::atomic<bool> stop{false};
  std::atomic<bool> source_ended{false};
  std::atomic<long> ticks_done{0};
};

struct Perception {
  std::string mode;       // gt | models
  bool gt_depth = false;  // tip depth from the ground-truth depth map
  std::optional<per::SegmentationModel> seg;
  std::unique_ptr<per::DepthPredictor> depth;
  std::unique_ptr<lapfov::planning::ViewGenerator> view;
  lapfov::planning::TargetDepthOptions depth_rule;
  bool interval_depth = false;
  Vec2 fixed_target_px = Vec2::Zero();
  double target_depth_m = 0.1;
  double tip_gate_px = 0.0;  // 0: largest component every frame (SPEC §6 default)
  int gate_reset_frames = 8;
};

/// Temporal gating of the tip point: the component of the tip mask nearest to the last accepted
/// tip, if within the gate, else none; the largest component when there is no lock (start, or
/// after `reset_after` rejected frames). A segmenter's stray blob elsewhere in the image (a
/// highlight, the shaft at the field stop) then cannot drag the servo away from the instrument.
class TipGate {
 public:
  TipGate(double gate_px, int reset_after) : gate_px_(gate_px), reset_after_(reset_after) {}
  std::optional<per::TipPoint> select(const cv::Mat& mask, bool* gated) {
    *gated = false;
    if (gate_px_ <= 0.0) return per::tip_point(mask);
    const int n = cv::connectedComponentsWithStats(mask != 0, labels_, stats_, centroids_, 8);
    if (n <= 1) return std::nullopt;
    int best = -1;
    double best_score = 0;
    for (int i = 1; i < n; ++i) {
      const cv::Point2d c(centroids_.at<double>(i, 0), centroids_.at<double>(i, 1));
      const int area = stats_.at<int>(i, cv::CC_STAT_AREA);
      const double score = locked_ ? -std::hypot(c.x - last_.x, c.y - last_.y) : area;
      if (best < 0 || score > best_score) best = i, best_score = score;
    }
    const cv::Point2d c(centroids_.at<double>(best, 0), centroids_.at<double>(best, 1));
    if (locked_ && -best_score > gate_px_) {
      *gated = true;
      if (++rejected_ >= reset_after_) locked_ = false;  // lost it: take the largest next time
      return std::nullopt;
    }
    locked_ = true;
    rejected_ = 0;
    last_ = c;
    per::TipPoint t;
    t.px = c;
    t.area_px = stats_.at<int>(best, cv::CC_STAT_AREA);
    return t;
  }

 private:
  double gate_px_;
  int reset_after_;
  bool locked_ = false;
  int rejected_ = 0;
  cv::Point2d last_;
  cv::Mat labels_, stats_, centroids_;
};

struct PerceptionResult {
  std::vector<FrameStat> frames;
  long camera_frames = 0, missed_frames = 0, no_tip_frames = 0, new_targets = 0;
  long gated_frames = 0;  // tip mask present, but no component inside the gate
  long udp_sent = 0, udp_failed = 0;
  double wall_s = 0;
  std::string error;
  cv::Mat first_frame, last_frame;  // annotated, BGR
};

void draw_annotation(cv::Mat& bgr, const Measurement& m, bool found, double t, double true_depth) {
  const cv::Point target(cvRound(m.target_px.x()), cvRound(m.target_px.y()));
  cv::drawMarker(bgr, target, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 14, 2);
  if (found)
    cv::circle(bgr, cv::Point(cvRound(m.tip_px.x()), cvRound(m.tip_px.y())), 5,
               cv::Scalar(0, 255, 0), 2);
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << "t " << t << " s  d " << std::setprecision(3)
    << (found ? m.depth_m : NAN) << " m";
  if (std::isfinite(true_depth)) s << " (true " << true_depth << ")";
  cv::putText(bgr, s.str(), cv::Point(6, 16), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

void perception_loop(Shared& sh, FrameSource& source, Perception& pc, const Options& o,
                     rb::UdpSender* udp, cv::VideoWriter* video, PerceptionResult& res) {
  const auto wall0 = Clock::now();
  try {
    const double rate = o.recorded() ? source.nominal_rate_hz() : o.camera_rate_hz;
    double next_t = 0.0;
    RobotSnapshot snap;
    bool have_snap = false;
    std::uint64_t frame = 0;
    TipGate gate(pc.tip_gate_px, pc.gate_reset_frames);
    Measurement m;
    m.target_px = pc.fixed_target_px;
    m.target_depth_m = pc.target_depth_m;
    while (!sh.stop.load()) {
      if (sh.robot_state.read(snap)) have_snap = true;
      if (!have_snap || snap.time_s + 1e-9 < next_t) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        continue;
      }
      // Latest-frame policy: camera frames that arrived while we were busy are skipped.
      const long behind = static_cast<long>(std::floor((snap.time_s - next_t) * rate + 1e-9));
      res.camera_frames += behind + 1;
      res.missed_frames += behind;
      next_t += (behind + 1) / rate;
      if (o.recorded()) {
        // A recording has every frame: read (and drop) the ones we are behind on.
        Frame skip;
        for (long i = 0; i < behind; ++i)
          if (!source.grab(snap.time_s, snap.T_base_ee, skip)) {
            sh.source_ended = true;
            break;
          }
        if (sh.source_ended) break;
      }
      FrameStat st;
      st.t_capture_s = snap.time_s;
      const auto t0 = Clock::now();
      Frame f;
      if (!source.grab(snap.time_s, snap.T_base_ee, f)) {
        sh.source_ended = true;
        break;
      }
      st.grab_ms = ms_since(t0);
      cv::Mat mask, depth;
      const auto t1 = Clock::now();
      if (pc.mode == "gt") {
        mask = f.gt_tip_mask;
      } else {
        mask = pc.seg->predict_mask(f.rgb);
      }
      st.seg_ms = ms_since(t1);
      bool gated = false;
      const auto tip = gate.select(mask, &gated);
      res.gated_frames += gated;
      const auto t2 = Clock::now();
      double depth_m = NAN;
      if (tip) {
        if (pc.gt_depth) {
          depth = f.gt_depth;
        } else {
          depth = pc.depth->predict(f.rgb);
        }
        depth_m = per::median_in_mask(depth, mask);
      }
      st.depth_ms = ms_since(t2);
      st.tip_found = tip.has_value() && std::isfinite(depth_m);
      if (tip) st.tip_u_px = tip->px.x, st.tip_v_px = tip->px.y;
      st.depth_m = depth_m;
      if (!f.gt_tip_mask.empty()) {
        const auto gt_tip = per::tip_point(f.gt_tip_mask);
        if (gt_tip) st.gt_tip_u_px = gt_tip->px.x, st.gt_tip_v_px = gt_tip->px.y;
        if (gt_tip && tip)
          st.tip_err_px = std::hypot(tip->px.x - gt_tip->px.x, tip->px.y - gt_tip->px.y);
        if (!f.gt_depth.empty() && gt_tip) {
          st.gt_depth_m = per::median_in_mask(f.gt_depth, f.gt_tip_mask);
          if (std::isfinite(depth_m)) st.depth_err_m = depth_m - st.gt_depth_m;
        }
      }
      m.frame = ++frame;
      m.t_capture_s = snap.time_s;
      m.has_pose = f.has_pose;
      m.T_base_ee = f.T_base_ee;
      m.new_target = false;
      if (st.tip_found) {
        m.tip_px = Vec2(tip->px.x, tip->px.y);
        m.depth_m = depth_m;
        if (pc.view) {
          const auto d = pc.view->update(
              cv::Point2f(static_cast<float>(tip->px.x), static_cast<float>(tip->px.y)));
          if (d.valid) {
            m.target_px = Vec2(d.target_px.x, d.target_px.y);
            m.new_target = d.new_target;
            res.new_targets += d.new_target;
          }
        }
        m.target_depth_m = pc.interval_depth
                               ? lapfov::planning::target_depth_m(depth_m, pc.depth_rule)
                               : pc.target_depth_m;
        sh.measurement.write(m);
      } else {
        ++res.no_tip_frames;  // nothing published: the control side sees the age grow
      }
      st.latency_ms = ms_since(t0);
      if (udp) {
        rb::TipPacket p;
        p.sequence = static_cast<std::uint32_t>(frame);
        p.stamp_s = snap.time_s;
        p.tip_u_px = st.tip_found ? m.tip_px.x() : 0.0;
        p.tip_v_px = st.tip_found ? m.tip_px.y() : 0.0;
        p.tip_depth_m = st.tip_found ? m.depth_m : 0.0;
        p.target_u_px = m.target_px.x();
        p.target_v_px = m.target_px.y();
        p.target_depth_m = m.target_depth_m;
        p.status = rb::kTargetValid | (st.tip_found ? rb::kTipValid | rb::kDepthValid : 0u) |
                   (m.new_target ? rb::kTargetChanged : 0u) | (o.recorded() ? rb::kReplay : 0u);
        udp->send(p) ? ++res.udp_sent : ++res.udp_failed;
      }
      {
        // Annotated frames: the video (optional), the first and the latest (report figures).
        cv::Mat bgr;
        cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
        draw_annotation(bgr, m, st.tip_found, snap.time_s, f.true_depth_m);
        if (video && video->isOpened()) video->write(bgr);
        if (res.first_frame.empty()) res.first_frame = bgr;
        res.last_frame = bgr;
      }
      res.frames.push_back(st);
    }
  } catch (const std::exception& e) {
    res.error = e.what();
    sh.stop = true;
  }
  res.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
}

struct ControlSetup {
  ctl::ServoModel model;
  ctl::SafetyLimiter* limiter = nullptr;
  ctl::Ur5Model ur5;
  ctl::ReferencePoints ref;
  rb::RobotBackend* backend = nullptr;
  DryRobot* dry = nullptr;
  const ToolScript* truth = nullptr;  // sim source: ground truth of the tool
  long n_ticks = 0;
  double time_scale = 1.0;
};

struct ControlResult {
  long ticks = 0, late_ticks = 0, backend_errors = 0;
  std::string stop_reason = "duration";
};

void control_loop(Shared& sh, const ControlSetup& cs, std::vector<TickRecord>& rec,
                  ControlResult& res) {
  const double dt = cs.backend->period_s();
  const auto wall_period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(dt / cs.time_scale));
  auto next_wall = Clock::now();
  ctl::ServoData data;
  Measurement latest;
  bool have = false;
  rb::RobotState st;
  long consecutive_errors = 0;
  long k = 0;
  for (; k < cs.n_ticks && !sh.stop.load(std::memory_order_relaxed); ++k) {
    if (sh.source_ended.load(std::memory_order_relaxed)) {
      res.stop_reason = "end of recording";
      break;
    }
    const rb::BackendStatus bs = cs.backend->read_state(st);
    if (bs != rb::BackendStatus::kOk) {
      ++res.backend_errors;
      if (++consecutive_errors > 25 || bs == rb::BackendStatus::kDisconnected) {
        res.stop_reason = std::string("backend: ") + rb::to_string(bs);
        break;
      }
      continue;
    }
    consecutive_errors = 0;
    RobotSnapshot snap;
    snap.time_s = st.time_s;
    snap.T_base_ee = st.T_base_ee;
    sh.robot_state.write(snap);
    if (sh.measurement.read(latest)) {
      have = true;
      if (cs.dry && latest.has_pose) cs.dry->set_pose(latest.T_base_ee);
    }

    const auto t0 = Clock::now();
    const Mat4 T_base_cam = st.T_base_ee * cs.model.T_ee_cam;
    const ctl::AffineFit fit = ctl::affine_between_views(T_base_cam, cs.model.T_base_nls, cs.ref);
    ctl::ServoInput in;
    in.T_base_ee = st.T_base_ee;
    in.tip_px = have ? latest.tip_px : Vec2(cs.model.camera.cx, cs.model.camera.cy);
    in.tip_depth_m = have ? latest.depth_m : 0.1;
    in.target_px = have ? latest.target_px : in.tip_px;
    in.target_depth_m = have ? latest.target_depth_m : in.tip_depth_m;
    in.dt_s = dt;
    in.A_cam_to_nls = fit.A;
    in.affine_valid = fit.ok;
    const ctl::ServoStatus status = ctl::servo_tick(cs.model, data, in);
    ctl::SafetyInput sin;
    sin.twist_base_ee = data.twist_base_ee;
    sin.q_rad = st.q_rad;
    sin.J_base_ee = ctl::ur5_jacobian(cs.ur5, st.q_rad);
    sin.rcm_error_m = data.e_r_m.norm();
    sin.measurement_age_s = have ? st.time_s - latest.t_capture_s : 1e9;
    sin.dt_s = dt;
    const ctl::SafetyOutput out = cs.limiter->step(sin);
    const rb::BackendStatus cb = cs.backend->command_twist(out.twist_base_ee);
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();

    TickRecord& r = rec[static_cast<std::size_t>(k)];
    r.t = st.time_s;
    r.T_base_ee = st.T_base_ee;
    r.T_base_cam = T_base_cam;
    r.meas_px = in.tip_px;
    r.meas_depth = in.tip_depth_m;
    r.age = sin.measurement_age_s;
    r.target_px = in.target_px;
    r.target_depth = in.target_depth_m;
    r.cmd = out.twist_base_ee;
    r.req = data.twist_base_ee;
    r.theta_deg = data.theta_star_rad / kDeg;
    r.rcm = data.e_r_m.norm();
    r.V = data.lyapunov_V;
    r.servo_status = static_cast<int>(status);
    r.safety_state = static_cast<int>(out.state);
    r.flags = out.flags;
    r.backend_status = static_cast<int>(cb);
    r.q = st.q_rad;
    r.tick_us = us;
    r.frame = have ? latest.frame : 0;
    r.mis_deg = fit.ok ? std::abs(ctl::misorientation_rad(fit.A)) / kDeg : NAN;
    if (cs.truth) {
      const sim::ToolState tool = cs.truth->at(st.time_s);
      r.tip_base = tool_reference_point(tool);
      const Vec3 p = core::transform_point(core::inverse(T_base_cam), r.tip_base);
      const auto px = cs.model.camera.project(p);
      r.true_px = px ? *px : Vec2(NAN, NAN);
      r.true_depth = p.z();
      r.err_px = r.true_px - r.target_px;
      r.depth_err = r.true_depth - r.target_depth;
    } else {
      r.err_px = r.meas_px - r.target_px;
      r.depth_err = r.meas_depth - r.target_depth;
    }
    sh.ticks_done.store(k + 1, std::memory_order_relaxed);

    if (!cs.backend->paces_itself()) {
      next_wall += wall_period;
      const auto now = Clock::now();
      if (now > next_wall + wall_period) {
        r.late = true;  // more than a period behind: do not try to catch up in a burst
        ++res.late_ticks;
        next_wall = now;
      }
      std::this_thread::sleep_until(next_wall);
    }
  }
  res.ticks = k;
  cs.backend->stop();
  sh.stop = true;
}

// ------------------------------------------------------------------ outputs

double mean_finite(const std::vector<double>& v) {
  double s = 0;
  long n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : 0.0;
}

/// Percentile as JSON; null when there is no finite value (e.g. no ground truth).
nlohmann::json pct(const std::vector<double>& v, double p) {
  for (double x : v)
    if (std::isfinite(x)) return lapfov::deploy::percentile(v, p);
  return nlohmann::json();
}

double as_double(const nlohmann::json& j) {
  return j.is_number() ? j.get<double>() : NAN;
}

nlohmann::json nullable(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

int run(const Options& o) {
  o.validate();
  const auto wall_start = Clock::now();
  const double dt = 1.0 / o.rate_hz;
  fs::create_directories(o.out_dir);

  // ---- source, camera, robot start
  ctl::Ur5Model ur5;
  ur5.validate();
  Mat4 T_ee_cam = sim::default_T_ee_cam();
  core::PinholeCamera cam =
      core::PinholeCamera::from_hfov(o.image_width, o.image_height, o.hfov_deg * kDeg);
  std::unique_ptr<SimScene> scene;
  ToolScript script;
  std::unique_ptr<FrameSource> source;
  Mat4 T_base_cam0 = Mat4::Identity();
  Vec3 trocar = Vec3::Zero();
  Vec6 q0 = Vec6::Zero();
  Vec3 plane_p = Vec3::Zero(), plane_n = Vec3::UnitZ();
  std::string scene_note;
  if (o.source == "sim") {
    scene = std::make_unique<SimScene>(make_sim_scene(o, T_ee_cam, ur5));
    script.scene = scene.get();
    script.o = &o;
    script.duration_s = o.duration_s;
    T_base_cam0 = scene->T_base_cam0;
    trocar = scene->scope_trocar;
    q0 = scene->q0;
    // MRC reference plane: the phantom's base plane through the tool tip (paper Fig. 6 boards).
    plane_p = scene->tool0.tip_base;
    plane_n = scene->phantom.T_base_phantom.block<3, 1>(0, 2);
    source = std::make_unique<SimSource>(*scene, script, cam, T_ee_cam, o.camera_rate_hz, o.seed);
  } else {
    cv::Size size;
    if (o.source == "video") {
      auto v = std::make_unique<VideoSource>(o.input);
      size = v->size();
      source = std::move(v);
    } else if (o.source == "folder") {
      auto v = std::make_unique<FolderSource>(o.input, o.camera_rate_hz);
      size = v->size();
      source = std::move(v);
    } else {
      auto v = std::make_unique<Hdf5Source>(o.input, o.sequence);
      const auto& meta = v->meta();
      if (o.perception == "gt" && !(meta.has_depth && meta.has_tip_mask))
        throw std::invalid_argument(o.input + ": --perception gt needs depth and tip_mask fields");
      size = cv::Size(meta.width, meta.height);
      cam = core::PinholeCamera::from_K(meta.K, meta.width, meta.height);
      T_ee_cam = meta.T_ee_cam;
      T_base_cam0 = v->first_pose() * T_ee_cam;
      source = std::move(v);
    }
    if (o.source != "hdf5") {
      // Video and image folders carry no poses: a nominal start pose (servo_sim's trocar, a
      // 25-degree oblique view) for the dry controller and the MRC reference.
      cam = core::PinholeCamera::from_hfov(size.width, size.height, o.hfov_deg * kDeg);
      T_base_cam0 = core::camera_through_trocar(Vec3(0.40, 0.0, 0.16),
                                                Vec3(std::sin(25 * kDeg), 0, -std::cos(25 * kDeg)),
                                                o.insertion_m, Vec3(0, -1, 0));
    }
    trocar = core::transform_point(T_base_cam0, Vec3(0, 0, -o.insertion_m));
    plane_p = core::transform_point(T_base_cam0, Vec3(0, 0, o.target_depth_m));
    plane_n = -T_base_cam0.block<3, 1>(0, 2);
    scene_note = "recorded source: the robot is not driven (dry run on the " +
                 std::string(o.source == "hdf5" ? "logged" : "start") + " pose)";
  }

  // ---- perception models (a missing file is a one-line error, exit 2)
  Perception pc;
  pc.mode = o.perception;
  pc.gt_depth = o.perception == "gt" || o.depth_source == "gt";
  if (pc.mode == "models") {
    std::vector<std::string> files{o.seg_model};
    if (!pc.gt_depth) files.push_back(o.depth_model);
    for (const std::string& p : files)
      if (!fs::exists(p))
        throw std::invalid_argument("model file " + p +
                                    " not found (train/publish it, or run with --perception gt)");
    per::set_inference_threads(o.torch_threads);
    pc.seg.emplace(per::SegmentationModel::load(o.seg_model));
    if (!pc.gt_depth) pc.depth = std::make_unique<per::DepthPredictor>(o.depth_model);
  }

  // ---- targets
  pc.fixed_target_px =
      o.target_px.empty() ? Vec2(cam.cx, cam.cy) : Vec2(o.target_px[0], o.target_px[1]);
  pc.target_depth_m = o.target_depth_m;
  pc.tip_gate_px = o.tip_gate_px;
  pc.depth_rule.min_depth_m = o.depth_lo_m;
  pc.depth_rule.max_depth_m = o.depth_hi_m;
  pc.depth_rule.validate();
  pc.interval_depth = o.depth_rule == "interval";
  std::string target_source = o.target_px.empty() ? "fixed: image centre" : "fixed: --target-px";
  if (!o.heatmap.empty()) {
    if (!fs::exists(o.heatmap))
      throw std::invalid_argument("--heatmap " + o.heatmap + ": no such file");
    const cv::Mat dm = lapfov::data::read_heatmap(o.heatmap);
    pc.view =
        std::make_unique<lapfov::planning::ViewGenerator>(dm, cv::Size(cam.width, cam.height));
    target_source = "view generator over " + o.heatmap;
  }

  // ---- controller, limiter, backend
  ControlSetup cs;
  cs.ur5 = ur5;
  ctl::ServoModel& model = cs.model;
  lapfov::deploy::apply_servo_options(o, model);
  model.camera = cam;
  model.T_ee_cam = T_ee_cam;
  const ctl::SafetyLimits limits = lapfov::deploy::safety_limits(o);
  ctl::SafetyLimiter limiter(limits);
  cs.limiter = &limiter;

  std::unique_ptr<rb::RobotBackend> backend;
  std::unique_ptr<rb::UdpSender> udp;
  DryRobot* dry = nullptr;
  const bool dry_run = o.recorded() || o.backend == "udp";
  if (dry_run) {
    auto d = std::make_unique<DryRobot>(T_base_cam0 * core::inverse(T_ee_cam), dt);
    dry = d.get();
    backend = std::move(d);
    if (o.backend == "udp") udp = std::make_unique<rb::UdpSender>(o.udp_host, o.udp_port);
  } else if (o.backend == "sim") {
    rb::SimRobotOptions so;
    so.ur5 = ur5;
    so.q0_rad = q0;
    so.period_s = dt;
    so.T_ee_cam = T_ee_cam;
    so.p_base_trocar = trocar;
    backend = std::make_unique<rb::SimRobot>(so);
  } else {
    rb::UrScriptOptions uo;
    uo.host = o.ur_host;
    uo.port = o.ur_port;
    uo.period_s = dt;
    uo.read_timeout_s = std::max(0.1, 4 * dt);
    uo.speedl_time_s = o.speedl_time_s;
    uo.ur5 = ur5;
    auto ur = std::make_unique<rb::UrScriptRobot>(uo);
    // The scene is built around the arm's actual pose: move it rigidly onto the real camera.
    rb::RobotState s0;
    if (ur->read_state(s0) != rb::BackendStatus::kOk)
      throw std::runtime_error("no state from the UR controller at " + o.ur_host);
    const Mat4 T_fix = s0.T_base_ee * T_ee_cam * core::inverse(T_base_cam0);
    sim::PhantomOptions po = scene->phantom.options;
    po.T_base_phantom = T_fix * scene->phantom.T_base_phantom;
    scene->phantom = sim::make_phantom(po, scene->phantom_seed);
    scene->tool0.tip_base = core::transform_point(T_fix, scene->tool0.tip_base);
    scene->tool0.axis_base = T_fix.topLeftCorner<3, 3>() * scene->tool0.axis_base;
    scene->tool_trocar = core::transform_point(T_fix, scene->tool_trocar);
    trocar = core::transform_point(T_fix, trocar);
    T_base_cam0 = T_fix * T_base_cam0;
    plane_p = core::transform_point(T_fix, plane_p);
    plane_n = T_fix.topLeftCorner<3, 3>() * plane_n;
    backend = std::move(ur);
  }
  model.p_base_trocar = trocar;
  model.T_base_nls = T_base_cam0;
  model.validate();
  cs.ref = ctl::reference_grid(plane_p, plane_n, T_base_cam0, 7, 0.01);
  cs.backend = backend.get();
  cs.dry = dry;
  cs.truth = o.source == "sim" ? &script : nullptr;
  cs.n_ticks = std::lround(o.duration_s * o.rate_hz);
  cs.time_scale = o.time_scale;

  cv::VideoWriter video;
  if (!o.video_out.empty()) {
    video.open(o.video_out, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
               o.recorded() ? source->nominal_rate_hz() : o.camera_rate_hz,
               cv::Size(cam.width, cam.height));
    if (!video.isOpened())
      throw std::invalid_argument("--video " + o.video_out + ": cannot open for writing");
  }

  // ---- run
  std::vector<TickRecord> rec(static_cast<std::size_t>(cs.n_ticks));
  Shared sh;
  PerceptionResult pres;
  ControlResult cres;
  if (!o.quiet) {
    std::cerr << "deploy: source " << o.source << ", backend " << backend->name() << ", perception "
              << o.perception << (o.perception == "models" && pc.gt_depth ? " (GT depth)" : "")
              << ", target " << target_source << ", " << o.duration_s << " s at " << o.rate_hz
              << " Hz";
    if (!scene_note.empty()) std::cerr << " (" << scene_note << ")";
    std::cerr << "\n";
  }
  std::thread perception_thread(perception_loop, std::ref(sh), std::ref(*source), std::ref(pc),
                                std::cref(o), udp.get(), video.isOpened() ? &video : nullptr,
                                std::ref(pres));
  std::thread control_thread(control_loop, std::ref(sh), std::cref(cs), std::ref(rec),
                             std::ref(cres));
  {
    core::Progress progress(cs.n_ticks, "deploy " + o.source + "/" + o.perception, "ticks",
                            std::cerr, o.quiet ? 1e9 : 2.0);
    long shown = 0;
    while (!sh.stop.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const long d = sh.ticks_done.load();
      progress.advance(d - shown);
      shown = d;
    }
    if (!o.quiet) progress.finish();
  }
  control_thread.join();
  sh.stop = true;
  perception_thread.join();
  if (!pres.error.empty()) throw std::runtime_error("perception: " + pres.error);
  rec.resize(static_cast<std::size_t>(cres.ticks));
  if (rec.empty()) throw std::runtime_error("no control tick ran (" + cres.stop_reason + ")");

  // ---- log
  std::vector<std::string> cols = lapfov::deploy::servo_log_columns();
  for (const char* c : {"frame", "late", "backend_status"}) cols.push_back(c);
  lapfov::app::CsvWriter csv(o.out_dir + "/deploy_log.csv", cols);
  const double seg_len =
      o.source == "sim" && o.motion == "relocate" ? o.relocate_period_s : o.duration_s + 1.0;
  struct Segment {
    double start = 0, converged_at = -1, end_err_px = 0, end_depth_m = 0, max_rcm_m = 0;
  };
  std::vector<Segment> segments;
  lapfov::deploy::ErrorTrace trace;
  std::vector<double> tick_us, mis_all, age_all;
  double max_rcm = 0;
  long stale = 0, faults = 0, limited = 0;
  const int decimate = std::max(1, o.rate_hz / 50);
  for (std::size_t k = 0; k < rec.size(); ++k) {
    const TickRecord& r = rec[k];
    const int sg = static_cast<int>(r.t / seg_len);
    while (static_cast<int>(segments.size()) <= sg) {
      segments.push_back({});
      segments.back().start = segments.size() == 1 ? 0.0 : (segments.size() - 1) * seg_len;
    }
    Segment& s = segments.back();
    const double depth = cs.truth ? r.true_depth : r.meas_depth;
    const double e = r.err_px.norm();
    const bool ok_now =
        std::isfinite(e) && e < o.converged_px && depth >= o.depth_lo_m && depth <= o.depth_hi_m;
    if (ok_now && s.converged_at < 0) s.converged_at = r.t - s.start;
    if (!ok_now) s.converged_at = -1;
    s.end_err_px = e;
    s.end_depth_m = depth;
    s.max_rcm_m = std::max(s.max_rcm_m, r.rcm);
    max_rcm = std::max(max_rcm, r.rcm);
    tick_us.push_back(r.tick_us);
    mis_all.push_back(r.mis_deg);
    age_all.push_back(r.age < 1e8 ? r.age : NAN);
    stale += r.safety_state == static_cast<int>(ctl::SafetyState::kStale);
    faults += r.safety_state == static_cast<int>(ctl::SafetyState::kFault);
    limited += r.safety_state == static_cast<int>(ctl::SafetyState::kLimited);
    std::vector<double> row;
    row.reserve(cols.size());
    row.push_back(r.t);
    lapfov::deploy::add_matrix_values(row, r.T_base_ee);
    lapfov::deploy::add_matrix_values(row, r.T_base_cam);
    for (int i = 0; i < 3; ++i) row.push_back(r.tip_base(i));
    row.insert(row.end(), {r.meas_px.x(), r.meas_px.y(), r.meas_depth, r.age < 1e8 ? r.age : NAN,
                           r.true_px.x(), r.true_px.y(), r.true_depth, r.target_px.x(),
                           r.target_px.y(), r.target_depth});
    for (int i = 0; i < 6; ++i) row.push_back(r.cmd(i));
    for (int i = 0; i < 6; ++i) row.push_back(r.req(i));
    row.insert(row.end(), {r.err_px.x(), r.err_px.y(), e, r.depth_err, r.mis_deg, r.theta_deg,
                           r.rcm, r.V, static_cast<double>(r.servo_status),
                           static_cast<double>(r.safety_state), static_cast<double>(r.flags)});
    for (int i = 0; i < 6; ++i) row.push_back(r.q(i));
    row.push_back(r.tick_us);
    row.insert(row.end(), {static_cast<double>(r.frame), r.late ? 1.0 : 0.0,
                           static_cast<double>(r.backend_status)});
    csv.row(row);
    if (k % decimate == 0)
      trace.push(r.t, r.err_px.x(), r.err_px.y(), r.depth_err, r.mis_deg, r.rcm);
  }

  {
    // Per processed frame: what perception saw against the renderer's ground truth.
    lapfov::app::CsvWriter pcsv(
        o.out_dir + "/perception_log.csv",
        {"t_capture_s", "tip_found", "tip_u_px", "tip_v_px", "depth_m", "gt_tip_u_px",
         "gt_tip_v_px", "gt_depth_m", "tip_error_px", "depth_error_m", "latency_ms", "frame_ms",
         "segmentation_ms", "depth_ms"});
    for (const FrameStat& f : pres.frames)
      pcsv.row({f.t_capture_s, f.tip_found ? 1.0 : 0.0, f.tip_u_px, f.tip_v_px, f.depth_m,
                f.gt_tip_u_px, f.gt_tip_v_px, f.gt_depth_m, f.tip_err_px, f.depth_err_m,
                f.latency_ms, f.grab_ms, f.seg_ms, f.depth_ms});
  }

  // ---- summary
  const TickRecord& last = rec.back();
  const double sim_time = last.t + dt;
  std::vector<double> lat, tip_err, depth_rel, seg_ms, depth_ms, grab_ms;
  for (const FrameStat& f : pres.frames) {
    lat.push_back(f.latency_ms);
    seg_ms.push_back(f.seg_ms);
    depth_ms.push_back(f.depth_ms);
    grab_ms.push_back(f.grab_ms);
    tip_err.push_back(f.tip_err_px);
    if (std::isfinite(f.depth_err_m) && f.gt_depth_m > 0)
      depth_rel.push_back(std::abs(f.depth_err_m) / f.gt_depth_m);
  }
  nlohmann::json seg_json = nlohmann::json::array();
  bool all_conv = true;
  double worst_conv = 0, worst_end = 0;
  for (const Segment& s : segments) {
    seg_json.push_back({{"start_s", s.start},
                        {"time_to_converge_s",
                         s.converged_at >= 0 ? nlohmann::json(s.converged_at) : nlohmann::json()},
                        {"final_error_px", nullable(s.end_err_px)},
                        {"final_depth_m", nullable(s.end_depth_m)},
                        {"max_rcm_error_m", s.max_rcm_m}});
    all_conv = all_conv && s.converged_at >= 0;
    worst_conv = std::max(worst_conv, s.converged_at);
    worst_end = std::max(worst_end, s.end_err_px);
  }
  const double final_depth = cs.truth ? last.true_depth : last.meas_depth;
  const long processed = static_cast<long>(pres.frames.size());
  nlohmann::json summary = {
      {"tool", "deploy"},
      {"source", o.source},
      {"backend", backend->name()},
      {"perception_mode", o.perception},
      {"depth_source", o.perception == "gt" ? "gt" : o.depth_source},
      {"models", o.perception == "models"
                     ? nlohmann::json({{"segmentation", o.seg_model}, {"depth", o.depth_model}})
                     : nlohmann::json()},
      {"target", target_source},
      {"motion", o.source == "sim" ? o.motion : "recorded"},
      {"orientation", o.orientation},
      {"rate_hz", o.rate_hz},
      {"camera_rate_hz", o.recorded() ? source->nominal_rate_hz() : o.camera_rate_hz},
      {"time_scale", o.time_scale},
      {"duration_s", sim_time},
      {"stop_reason", cres.stop_reason},
      {"errors_are", cs.truth ? "true tool position (simulator ground truth) vs target"
                              : "measured tip vs target"},
      {"time_to_converge_s", all_conv ? nlohmann::json(worst_conv) : nlohmann::json()},
      {"converged_px", o.converged_px},
      {"final_error_px", nullable(last.err_px.norm())},
      {"final_measured_error_px", nullable((last.meas_px - last.target_px).norm())},
      {"final_depth_m", nullable(final_depth)},
      {"final_depth_error_m", nullable(final_depth - last.target_depth)},
      {"segments_worst_final_error_px", nullable(worst_end)},
      {"max_rcm_error_m", max_rcm},
      {"misorientation_mean_deg", mean_finite(mis_all)},
      {"misorientation_p95_deg", pct(mis_all, 0.95)},
      {"misorientation_max_deg", pct(mis_all, 1.0)},
      {"perception",
       {{"frames_processed", processed},
        {"camera_frames", pres.camera_frames},
        {"dropped_frames", pres.missed_frames},
        {"no_tip_frames", pres.no_tip_frames},
        {"gated_frames", pres.gated_frames},
        {"rate_hz", processed / sim_time},
        {"latency_ms_p50", pct(lat, 0.5)},
        {"latency_ms_p95", pct(lat, 0.95)},
        {"grab_ms_p50", pct(grab_ms, 0.5)},
        {"segmentation_ms_p50", pct(seg_ms, 0.5)},
        {"depth_ms_p50", pct(depth_ms, 0.5)},
        {"measurement_age_s_p50", pct(age_all, 0.5)},
        {"measurement_age_s_p95", pct(age_all, 0.95)},
        {"tip_error_vs_gt_mask_px_p50", pct(tip_err, 0.5)},
        {"tip_error_vs_gt_mask_px_p95", pct(tip_err, 0.95)},
        {"depth_absrel_vs_gt_p50", pct(depth_rel, 0.5)},
        {"depth_absrel_vs_gt_mean",
         depth_rel.empty() ? nlohmann::json() : nlohmann::json(mean_finite(depth_rel))},
        {"new_targets", pres.new_targets},
        {"udp_sent", pres.udp_sent},
        {"udp_failed", pres.udp_failed}}},
      {"control",
       {{"ticks", cres.ticks},
        {"late_ticks", cres.late_ticks},
        {"backend_errors", cres.backend_errors},
        {"tick_time_p50_us", pct(tick_us, 0.5)},
        {"tick_time_p99_us", pct(tick_us, 0.99)}}},
      {"safety",
       {{"stale_ticks", stale},
        {"limited_ticks", limited},
        {"fault_ticks", faults},
        {"fault", ctl::to_string(limiter.fault())}}},
      {"wall_time_s", std::chrono::duration<double>(Clock::now() - wall_start).count()},
      {"segments", seg_json},
  };
  std::ofstream(o.out_dir + "/report.json") << summary.dump(2) << "\n";

  if (!pres.first_frame.empty()) {
    cv::Mat both;
    cv::hconcat(pres.first_frame, pres.last_frame, both);
    cv::imwrite(o.out_dir + "/frames.png", both);
  }

  // ---- figure and Markdown
  std::ostringstream title;
  title << "deploy " << o.source << (o.source == "sim" ? "/" + o.motion : "") << ", perception "
        << o.perception << (o.perception == "models" && pc.gt_depth ? " (GT depth)" : "")
        << ", orientation " << o.orientation << ", " << o.rate_hz << " Hz";
  lapfov::app::save_plot(
      lapfov::deploy::error_figure(title.str(), trace, o.depth_lo_m - o.target_depth_m,
                                   o.depth_hi_m - o.target_depth_m),
      o.out_dir + "/errors.png");
  {
    std::ofstream md(o.out_dir + "/report.md");
    auto num = [](const nlohmann::json& j, int prec = 3) {
      if (j.is_null()) return std::string("n/a");
      std::ostringstream s;
      s << std::setprecision(prec) << j.get<double>();
      return s.str();
    };
    const auto& P = summary["perception"];
    md << "# deploy report\n\n"
       << title.str() << ", " << num(summary["duration_s"]) << " s simulated"
       << " (" << cres.stop_reason << "), target: " << target_source << ".\n";
    if (!scene_note.empty()) md << "\n" << scene_note << ".\n";
    md << "\nErrors are " << summary["errors_are"].get<std::string>() << ".\n\n"
       << "| quantity | value |\n|---|---|\n"
       << "| final 2-D error [px] | " << num(summary["final_error_px"]) << " |\n"
       << "| final measured 2-D error [px] | " << num(summary["final_measured_error_px"]) << " |\n"
       << "| final tip depth [m] (target " << o.target_depth_m << ", band [" << o.depth_lo_m << ", "
       << o.depth_hi_m << "]) | " << num(summary["final_depth_m"]) << " |\n"
       << "| time to converge [s] (< " << o.converged_px
       << " px, depth in band, per segment, worst) | " << num(summary["time_to_converge_s"])
       << " |\n"
       << "| worst segment-end 2-D error [px] | " << num(summary["segments_worst_final_error_px"])
       << " |\n"
       << "| max RCM error [mm] | " << num(nlohmann::json(max_rcm * 1e3)) << " |\n"
       << "| misorientation mean / p95 / max [deg] | " << num(summary["misorientation_mean_deg"])
       << " / " << num(summary["misorientation_p95_deg"]) << " / "
       << num(summary["misorientation_max_deg"]) << " |\n"
       << "| perception rate [Hz] (camera " << num(summary["camera_rate_hz"]) << " Hz) | "
       << num(P["rate_hz"]) << " |\n"
       << "| perception latency p50 / p95 [ms] | " << num(P["latency_ms_p50"]) << " / "
       << num(P["latency_ms_p95"]) << " |\n"
       << "| segmentation / depth / frame p50 [ms] | " << num(P["segmentation_ms_p50"]) << " / "
       << num(P["depth_ms_p50"]) << " / " << num(P["grab_ms_p50"]) << " |\n"
       << "| measurement age p50 / p95 [s] | " << num(P["measurement_age_s_p50"]) << " / "
       << num(P["measurement_age_s_p95"]) << " |\n"
       << "| frames processed / dropped (busy) / no tip (of which gated) | "
       << P["frames_processed"] << " / " << P["dropped_frames"] << " / " << P["no_tip_frames"]
       << " (" << P["gated_frames"] << ") |\n"
       << "| tip point vs GT-mask tip p50 / p95 [px] | " << num(P["tip_error_vs_gt_mask_px_p50"])
       << " / " << num(P["tip_error_vs_gt_mask_px_p95"]) << " |\n"
       << "| tip depth AbsRel vs GT (mean) | " << num(P["depth_absrel_vs_gt_mean"]) << " |\n"
       << "| control tick p50 / p99 [us], late ticks | "
       << num(summary["control"]["tick_time_p50_us"]) << " / "
       << num(summary["control"]["tick_time_p99_us"]) << ", " << cres.late_ticks << " |\n"
       << "| safety: stale / limited / fault ticks, fault | " << stale << " / " << limited << " / "
       << faults << ", " << ctl::to_string(limiter.fault()) << " |\n"
       << "\nFiles: `deploy_log.csv` (per tick), `perception_log.csv` (per frame), `report.json`, "
          "`errors.png` (Fig. 7 layout), "
       << "`frames.png` (first | last annotated frame: green = measured tip, red = target)"
       << (o.video_out.empty() ? "" : ", the annotated video") << ".\n";
  }
  if (!o.quiet)
    std::cout << "deploy: final " << last.err_px.norm() << " px, depth " << final_depth
              << " m, max RCM " << max_rcm * 1e3 << " mm, misorientation max "
              << as_double(summary["misorientation_max_deg"]) << " deg, perception "
              << summary["perception"]["rate_hz"].get<double>() << " Hz -> " << o.out_dir << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "deploy: automated laparoscope FOV control, closed loop (SPEC §9).\n"
      "Perception thread (camera rate) + control thread (robot rate) joined by latest-value\n"
      "buffers; safety limiter always between controller and robot. All units SI (m, rad, s)\n"
      "unless a flag says deg/px. Writes <out>/deploy_log.csv, report.json, report.md, errors.png.",
      "deploy"};
  Options o;
  lapfov::app::add_config_option(app);
  app.add_option("--source", o.source,
                 "camera: sim (rendered phantom, closed loop) | video | folder | hdf5 (recorded: "
                 "the robot is not driven)")
      ->capture_default_str();
  app.add_option("--input", o.input, "video file / image folder / HDF5 sequence file");
  app.add_option("--sequence", o.sequence, "hdf5: sequence name (default: the first)");
  app.add_option("--backend", o.backend,
                 "robot: sim (UR5 kinematics) | urscript (UR real-time interface) | udp (send "
                 "measurements to a ROS-side controller; robot not driven)")
      ->capture_default_str();
  app.add_option("--perception", o.perception,
                 "models (segmenter + RoboDepth) | gt (ground-truth tip mask and depth: sim, hdf5)")
      ->capture_default_str();
  app.add_option("--seg-model", o.seg_model, "segmenter TorchScript (+ .json card)")
      ->capture_default_str();
  app.add_option("--depth-model", o.depth_model, "depth TorchScript (+ .json card)")
      ->capture_default_str();
  app.add_option("--torch-threads", o.torch_threads, "LibTorch intra-op threads")
      ->capture_default_str();
  app.add_option("--depth-source", o.depth_source,
                 "with --perception models: model (RoboDepth) | gt (segmenter tip, ground-truth "
                 "depth map: sim, hdf5)")
      ->capture_default_str();
  app.add_option("--tip-gate", o.tip_gate_px,
                 "tip tracking gate [px]: use the mask component nearest the last tip if within "
                 "this distance (else reject the frame); 0 = largest component every frame")
      ->capture_default_str();
  app.add_option("--motion", o.motion, "sim tool script: static|relocate|spiral")
      ->capture_default_str();
  app.add_option("--duration", o.duration_s, "simulated/control time [s]")->capture_default_str();
  app.add_option("--camera-rate", o.camera_rate_hz, "camera frame rate [Hz] (sim, folder)")
      ->capture_default_str();
  app.add_option("--time-scale", o.time_scale,
                 "simulated seconds per wall second (sim backend); < 1 gives perception more "
                 "wall time per simulated second")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "scene and noise seed")->capture_default_str();
  app.add_option("--out", o.out_dir, "output directory")->capture_default_str();
  app.add_option("--video", o.video_out, "annotated MJPG video (.avi) to write; empty = none");
  app.add_flag("--quiet", o.quiet, "no progress output");
  app.add_option("--image-width", o.image_width, "sim camera width [px]")->capture_default_str();
  app.add_option("--image-height", o.image_height, "sim camera height [px]")->capture_default_str();
  app.add_option("--hfov-deg", o.hfov_deg, "horizontal field of view [deg] (sim, video, folder)")
      ->capture_default_str();
  app.add_option("--start-depth", o.start_depth_m, "sim: tip depth of the start view [m]")
      ->capture_default_str();
  app.add_option("--insertion", o.insertion_m,
                 "recorded sources: trocar distance behind the lens [m]")
      ->capture_default_str();
  app.add_option("--heatmap", o.heatmap,
                 "heatmap HDF5 (build_heatmap): targets from the view generator");
  app.add_option("--target-px", o.target_px, "fixed target pixel u v [px] (default: image centre)")
      ->expected(2);
  app.add_option("--depth-rule", o.depth_rule,
                 "fixed (servo to --target-depth) | interval (no depth error inside [lo, hi])")
      ->capture_default_str();
  lapfov::deploy::add_servo_options(app, o);
  app.add_option("--ur-host", o.ur_host, "urscript: controller IPv4 address")
      ->capture_default_str();
  app.add_option("--ur-port", o.ur_port, "urscript: real-time interface port")
      ->capture_default_str();
  app.add_option("--speedl-time", o.speedl_time_s, "urscript: speedl t, host-silence watchdog [s]")
      ->capture_default_str();
  app.add_option("--udp-host", o.udp_host, "udp: controller IPv4 address")->capture_default_str();
  app.add_option("--udp-port", o.udp_port, "udp: controller port")->capture_default_str();
  return lapfov::app::run_main(app, argc, argv, [&] { return run(o); });
}
