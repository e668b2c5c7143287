// Deployment: setup of the online pipeline (source, models, scene, controller, backend) and its
// two threads. The report of a run is in deploy_report.cpp.
#include "lapfov/runtime/deployment.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "lapfov/control/control_period.hpp"
#include "lapfov/core/rcm.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/heatmap_io.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/perception/tip.hpp"
#include "lapfov/planning/view_generator.hpp"
#include "lapfov/robot/dry_robot.hpp"
#include "lapfov/robot/latest_value.hpp"
#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/robot/udp_bridge.hpp"
#include "lapfov/robot/ur_realtime.hpp"
#include "lapfov/runtime/fault_injection.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/runtime/tip_step.hpp"
#include "lapfov/sim/scenario.hpp"

namespace lapfov::runtime {

namespace fs = std::filesystem;
namespace ctl = lapfov::control;
using core::Mat4;
using core::Vec3;
using core::Vec6;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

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
  bool valid = true;  // false: perception refused the frame (FrameFault); the control side holds
  bool has_pose = false;
  Mat4 T_base_ee = Mat4::Identity();
};

struct Shared {
  robot::LatestValue<RobotSnapshot> robot_state;
  robot::LatestValue<Measurement> measurement;
  std::atomic<bool> stop{false};  // the control loop has ended: perception ends too
  std::atomic<bool> perception_failed{false};
  std::atomic<bool> sink_failed{false};  // the log sink threw: stop, the log cannot be kept
  std::atomic<bool> source_ended{false};
  std::atomic<long> ticks_done{0};  // ticks whose records are complete (release / acquire)
  // Frames perception has finished, measurement published (--clock simulated waits on it).
  std::atomic<long> frames_done{0};
  std::mutex frames_mutex;  // guards RunLog::frames (perception appends, run() streams)
};

// The frame schedule of a source that does not pace itself: frame j is due at robot time j / rate,
// so by time t frames 0 .. frames_due(t) - 1 are (one integer rule for both threads).
long frames_due(double t, double rate) {
  return static_cast<long>(std::floor((t + 1e-9) * rate)) + 1;
}

// --clock simulated: blocks until perception has finished every frame due by robot time t, or
// can finish no more (the source ended, perception failed, a stop request).
void wait_for_frames(const Shared& sh, double t, double rate, const std::atomic<int>* stop) {
  const long due = frames_due(t, rate);
  while (sh.frames_done.load(std::memory_order_acquire) < due && !sh.source_ended.load() &&
         !sh.perception_failed.load() && !(stop && stop->load(std::memory_order_relaxed)))
    std::this_thread::sleep_for(std::chrono::microseconds(50));
}

// Room past the duration for the ramp to rest after a stop request: the limiter's slowest ramp
// from its speed limits to zero, plus a margin.
long ramp_ticks(const ctl::SafetyLimits& l, double dt) {
  const double t = std::max(l.max_linear_speed_mps / l.max_linear_accel_mps2,
                            l.max_angular_speed_radps / l.max_angular_accel_radps2);
  return static_cast<long>(std::ceil(t / dt)) + 4;
}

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

// The frame's measurement against the source's ground truth, where it has one.
void score_against_truth(const data::SourceFrame& f, const TipResult& tip, FrameStat& st) {
  if (f.gt_tip_mask.empty()) return;
  const auto gt_tip = perception::tip_point(f.gt_tip_mask);
  if (!gt_tip) return;
  st.gt_tip_u_px = gt_tip->px.x;
  st.gt_tip_v_px = gt_tip->px.y;
  if (tip.found) st.tip_err_px = std::hypot(tip.px.x - gt_tip->px.x, tip.px.y - gt_tip->px.y);
  if (!f.gt_depth.empty()) {
    st.gt_depth_m = perception::median_in_mask(f.gt_depth, f.gt_tip_mask);
    if (tip.found) st.depth_err_m = tip.depth_m - st.gt_depth_m;
  }
}

robot::TipPacket tip_packet(const Measurement& m, bool found, bool replay) {
  robot::TipPacket p;
  p.sequence = static_cast<std::uint32_t>(m.frame);
  p.stamp_s = m.t_capture_s;
  p.tip_u_px = found ? m.tip_px.x() : 0.0;
  p.tip_v_px = found ? m.tip_px.y() : 0.0;
  p.tip_depth_m = found ? m.depth_m : 0.0;
  p.target_u_px = m.target_px.x();
  p.target_v_px = m.target_px.y();
  p.target_depth_m = m.target_depth_m;
  p.status = robot::kTargetValid | (found ? robot::kTipValid | robot::kDepthValid : 0u) |
             (m.new_target ? robot::kTargetChanged : 0u) | (replay ? robot::kReplay : 0u);
  return p;
}

}  // namespace

struct Deployment::Impl {
  DeployConfig cfg;
  ctl::Ur5Model ur5;
  Mat4 T_ee_cam = sim::default_T_ee_cam();
  core::PinholeCamera cam;
  std::unique_ptr<sim::PhantomScene> scene;
  std::unique_ptr<data::FrameSource> source;
  data::LiveCamera* camera = nullptr;  // --source camera: the live camera inside `source`
  Mat4 T_base_cam0 = Mat4::Identity();
  Vec3 trocar = Vec3::Zero(), plane_p = Vec3::Zero(), plane_n = Vec3::UnitZ();
  Vec6 q0 = Vec6::Zero();
  std::string scene_note, target_source;
  // perception
  std::optional<perception::SegmentationModel> seg;
  std::unique_ptr<perception::DepthPredictor> depth;
  std::unique_ptr<planning::ViewGenerator> view;
  planning::TargetDepthOptions depth_rule;
  Vec2 fixed_target_px = Vec2::Zero();
  // faults injected (the wrappers share the plan)
  FaultPlan faults;
  // control
  ctl::ControlModel control;
  std::unique_ptr<robot::RobotBackend> backend;
  robot::DryRobot* dry = nullptr;
  // A front end's camera and robot link (FrontEnd), taken over by open_source / make_backend.
  std::unique_ptr<data::LiveCamera> front_camera;
  std::unique_ptr<robot::RobotBackend> front_backend;
  std::unique_ptr<robot::UdpSender> udp;
  cv::VideoWriter video;

  void open_source();
  void load_models();
  void make_target();
  void make_backend();
  void place_at_arm(robot::RobotBackend& arm);
  void setup(const DeployConfig& config);
  void perception_loop(Shared& sh, RunLog& log, std::string& error,
                       const std::function<void(const FrameStat&)>& frame_done);
  void process_frame(Shared& sh, TipStep& step, const data::SourceFrame& f, Measurement& m,
                     RunLog& log, FrameStat& st);
  void publish_invalid(Shared& sh, Measurement& m, FrameStat& st, FrameFault why, RunLog& log);
  void control_loop(Shared& sh, RunLog& log, ctl::ControlData& data, const std::atomic<int>* stop);
  static bool record_missing_state(RunLog& log, long k, double dt, robot::BackendStatus bs,
                                   bool stopping, long consecutive_errors);
};

void Deployment::Impl::open_source() {
  cam = core::PinholeCamera::from_hfov(cfg.image_width, cfg.image_height, cfg.hfov_deg * kDeg);
  if (cfg.source == SourceKind::kSim) {
    sim::PhantomSceneOptions so;
    so.seed = cfg.seed;
    so.image_width = cfg.image_width;
    so.image_height = cfg.image_height;
    so.hfov_rad = cfg.hfov_deg * kDeg;
    so.start_depth_m = cfg.start_depth_m;
    so.T_ee_cam = T_ee_cam;
    scene = std::make_unique<sim::PhantomScene>(sim::make_phantom_scene(so, ur5));
    T_base_cam0 = scene->T_base_cam0;
    trocar = scene->scope_trocar;
    q0 = scene->q0;
    plane_p = scene->plane_point();
    plane_n = scene->plane_normal();
    source = std::make_unique<SimFrameSource>(*scene, cfg.script, cam, T_ee_cam, cfg.camera_rate_hz,
                                              cfg.seed);
    return;
  }
  if (cfg.source == SourceKind::kHdf5) {
    if (!fs::exists(cfg.input))
      throw data::DataError("--input " + cfg.input + ": no such file or folder");
    if (!data::is_hdf5_file(cfg.input))
      throw data::DataError("--input " + cfg.input + ": not an HDF5 sequence file");
    data::SequenceFile file(cfg.input);
    if (file.names().empty()) throw data::DataError(cfg.input + ": no sequences");
    const std::string name = cfg.sequence.empty() ? file.names().front() : cfg.sequence;
    const data::SequenceMeta meta = file.meta(name);
    data::Hdf5SourceOptions ho;
    ho.sequences = {name};
    // Ground truth where the run needs it (the source refuses a file without it), and where the
    // file has it anyway, to score the perception against.
    ho.depth = cfg.gt_depth() || meta.has_depth;
    ho.tip_mask = cfg.masks == MaskSource::kGroundTruth || meta.has_tip_mask;
    source = data::open_hdf5_frames(cfg.input, ho);
    cam = core::PinholeCamera::from_K(meta.K, meta.width, meta.height);
    T_ee_cam = meta.T_ee_cam;
    T_base_cam0 = file.poses(name).front() * T_ee_cam;
  } else if (cfg.live_camera()) {
    data::CameraOptions co;
    co.reconnect_interval_s = 0.0;  // a disconnect or the end of the stream ends the run
    std::unique_ptr<data::LiveCamera> live =
        front_camera ? std::move(front_camera) : data::open_camera(cfg.input, co);
    camera = live.get();
    source = std::move(live);
  } else {
    source = cfg.source == SourceKind::kVideo
                 ? data::open_video(cfg.input)
                 : data::open_image_folder(cfg.input, cfg.camera_rate_hz);
  }
  if (cfg.source != SourceKind::kHdf5) {
    // Video, image folders and a live camera carry no poses: a nominal start pose (servo_sim's
    // trocar, a 25-degree oblique view) for the dry controller and the MRC reference; a camera
    // that drives the arm takes its start pose from the arm (make_backend).
    const cv::Size size = source->frame_size();
    cam = core::PinholeCamera::from_hfov(size.width, size.height, cfg.hfov_deg * kDeg);
    if (cfg.calibration) {
      const data::Calibration& cal = *cfg.calibration;
      if ((cal.image_width && cal.image_width != size.width) ||
          (cal.image_height && cal.image_height != size.height))
        throw data::DataError("--calibration is for " + std::to_string(cal.image_width) + "x" +
                              std::to_string(cal.image_height) + " frames, the camera delivers " +
                              std::to_string(size.width) + "x" + std::to_string(size.height));
      cam = core::PinholeCamera::from_K(cal.K, size.width, size.height);
      T_ee_cam = cal.T_ee_cam;
    }
    T_base_cam0 = core::camera_through_trocar(Vec3(0.40, 0.0, 0.16),
                                              Vec3(std::sin(25 * kDeg), 0, -std::cos(25 * kDeg)),
                                              cfg.insertion_m, Vec3(0, -1, 0));
  }
  trocar = core::transform_point(T_base_cam0, Vec3(0, 0, -cfg.insertion_m));
  plane_p = core::transform_point(T_base_cam0, Vec3(0, 0, cfg.target_depth_m));
  plane_n = -T_base_cam0.block<3, 1>(0, 2);
  if (cfg.dry_run() && !front_backend)  // before make_backend: a front end's arm counts
    scene_note = std::string(cfg.live_camera() ? "live camera" : "recorded source") +
                 ": the robot is not driven (dry run on the " +
                 (cfg.source == SourceKind::kHdf5 ? "logged" : "start") + " pose)";
}

void Deployment::Impl::load_models() {
  if (cfg.masks == MaskSource::kGroundTruth) return;
  std::vector<std::string> files{cfg.seg_model};
  if (!cfg.gt_depth()) files.push_back(cfg.depth_model);
  for (const std::string& p : files)
    if (!fs::exists(p))
      throw std::invalid_argument("model file " + p +
                                  " not found (train/publish it, or run with --perception gt)");
  perception::set_inference_threads(cfg.threads);
  perception::keep_inference_memory();  // no page faults on every forward (inference.hpp)
  seg.emplace(perception::SegmentationModel::load(cfg.seg_model));
  if (!cfg.gt_depth()) depth = std::make_unique<perception::DepthPredictor>(cfg.depth_model);
}

void Deployment::Impl::make_target() {
  // A target off the picture cannot be reached: refused (pixel centres at 0 .. W-1).
  if (cfg.target_px) {
    const Vec2& t = *cfg.target_px;
    if (!(t.x() >= -0.5 && t.x() <= cam.width - 0.5 && t.y() >= -0.5 &&
          t.y() <= cam.height - 0.5)) {
      std::ostringstream m;
      m << "--target-px " << t.x() << " " << t.y() << " lies outside the " << cam.width << "x"
        << cam.height << " image";
      throw std::invalid_argument(m.str());
    }
  }
  fixed_target_px = cfg.target_px ? *cfg.target_px : Vec2(cam.cx, cam.cy);
  depth_rule.min_depth_m = cfg.depth_lo_m;
  depth_rule.max_depth_m = cfg.depth_hi_m;
  depth_rule.validate();
  target_source = cfg.target_px ? "fixed: --target-px" : "fixed: image centre";
  if (cfg.heatmap.empty()) return;
  if (!fs::exists(cfg.heatmap))
    throw std::invalid_argument("--heatmap " + cfg.heatmap + ": no such file");
  view = std::make_unique<planning::ViewGenerator>(data::read_heatmap(cfg.heatmap),
                                                   cv::Size(cam.width, cam.height));
  target_source = "view generator over " + cfg.heatmap;
}

// The scene is built around the arm's actual pose: move it rigidly onto the real camera.
void Deployment::Impl::place_at_arm(robot::RobotBackend& arm) {
  robot::RobotState s0;
  if (const robot::BackendStatus st = robot::read_first_state(arm, s0);
      st != robot::BackendStatus::kOk)
    throw std::runtime_error(std::string("no state from the robot (") + arm.name() +
                             "): " + robot::to_string(st));
  const Mat4 T_fix = s0.T_base_ee * T_ee_cam * core::inverse(T_base_cam0);
  if (scene) {
    sim::move_scene(*scene, T_fix);
    trocar = scene->scope_trocar;
    T_base_cam0 = scene->T_base_cam0;
  } else {  // a live camera: the trocar --insertion behind the lens where the arm stands
    T_base_cam0 = s0.T_base_ee * T_ee_cam;
    trocar = core::transform_point(T_base_cam0, Vec3(0, 0, -cfg.insertion_m));
  }
  plane_p = core::transform_point(T_fix, plane_p);
  plane_n = T_fix.topLeftCorner<3, 3>() * plane_n;
}

void Deployment::Impl::make_backend() {
  const double dt = 1.0 / cfg.rate_hz;
  if (front_backend) {
    place_at_arm(*front_backend);
    backend = std::move(front_backend);
    // A front end's dry robot follows the frames' poses, as the dry run of a recording does.
    dry = dynamic_cast<robot::DryRobot*>(backend.get());
    if (cfg.backend == BackendKind::kUdp)
      udp = std::make_unique<robot::UdpSender>(cfg.udp_host, cfg.udp_port);
  } else if (cfg.dry_run()) {
    auto d = std::make_unique<robot::DryRobot>(T_base_cam0 * core::inverse(T_ee_cam), dt);
    dry = d.get();
    backend = std::move(d);
    if (cfg.backend == BackendKind::kUdp)
      udp = std::make_unique<robot::UdpSender>(cfg.udp_host, cfg.udp_port);
  } else if (cfg.backend == BackendKind::kSim) {
    robot::SimRobotOptions so;
    so.ur5 = ur5;
    so.q0_rad = q0;
    so.period_s = dt;
    so.T_ee_cam = T_ee_cam;
    so.p_base_trocar = trocar;
    backend = std::make_unique<robot::SimRobot>(so);
  } else {
    auto ur = std::make_unique<robot::UrScriptRobot>(robot::UrScriptOptions::for_loop(
        cfg.ur_host, cfg.ur_port, dt, cfg.speedl_time_s, cfg.limits.max_linear_accel_mps2, ur5));
    place_at_arm(*ur);
    backend = std::move(ur);
  }
}

Deployment::Deployment(const DeployConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->setup(config);
}

Deployment::Deployment(const DeployConfig& config, FrontEnd front)
    : impl_(std::make_unique<Impl>()) {
  if (config.source != SourceKind::kCamera || !front.camera)
    throw std::invalid_argument("a front end needs --source camera and its camera");
  if (front.backend && !config.calibration)  // else the arm would be servoed on a nominal camera
    throw std::invalid_argument(
        "a front end that brings its own arm needs the camera's calibration (K, T_ee_cam)");
  impl_->front_camera = std::move(front.camera);
  impl_->front_backend = std::move(front.backend);
  impl_->setup(config);
}

void Deployment::Impl::setup(const DeployConfig& config) {
  Impl& d = *this;
  d.cfg = config;
  d.cfg.script.duration_s = config.duration_s;
  d.cfg.validate();
  d.ur5.validate();
  d.load_models();  // first: a live camera opened before them would drop frames while they load
  d.open_source();
  d.make_target();
  d.make_backend();
  if (!d.cfg.inject.empty()) {
    d.faults = FaultPlan(d.cfg.inject);
    d.source = std::make_unique<FaultyFrameSource>(std::move(d.source), d.faults);
    d.backend = std::make_unique<FaultyBackend>(std::move(d.backend), d.faults);
  }
  ctl::ServoModel& m = d.control.servo;
  m.gains = d.cfg.gains;
  m.orientation = d.cfg.orientation;
  m.jacobian = d.cfg.jacobian;
  m.camera = d.cam;
  m.T_ee_cam = d.T_ee_cam;
  m.p_base_trocar = d.trocar;
  m.T_base_nls = d.T_base_cam0;
  m.validate();
  d.control.ur5 = d.ur5;
  d.control.ref = ctl::reference_grid(d.plane_p, d.plane_n, d.T_base_cam0, 7, 0.01);
  if (!d.cfg.video_out.empty()) {
    d.video.open(
        d.cfg.video_out, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
        d.cfg.source != SourceKind::kSim ? d.source->nominal_rate_hz() : d.cfg.camera_rate_hz,
        cv::Size(d.cam.width, d.cam.height));
    if (!d.video.isOpened())
      throw std::invalid_argument("--video " + d.cfg.video_out + ": cannot open for writing");
  }
}

Deployment::~Deployment() = default;

const DeployConfig& Deployment::config() const {
  return impl_->cfg;
}
const char* Deployment::backend_name() const {
  return impl_->backend->name();
}
const std::string& Deployment::target_description() const {
  return impl_->target_source;
}
const std::string& Deployment::scene_note() const {
  return impl_->scene_note;
}
bool Deployment::drives_robot() const {
  return impl_->dry == nullptr && impl_->cfg.backend != BackendKind::kUdp;
}
double Deployment::camera_rate_hz() const {
  return impl_->cfg.source != SourceKind::kSim ? impl_->source->nominal_rate_hz()
                                               : impl_->cfg.camera_rate_hz;
}
bool Deployment::has_truth() const {
  return impl_->cfg.source == SourceKind::kSim;
}
double Deployment::period_s() const {
  return impl_->backend->period_s();
}

void Deployment::Impl::publish_invalid(Shared& sh, Measurement& m, FrameStat& st, FrameFault why,
                                       RunLog& log) {
  st.fault = static_cast<int>(why);
  log.frozen_frames += why == FrameFault::kFrozen;
  log.camera_errors += why == FrameFault::kCameraError;
  log.invalid_frames += why == FrameFault::kNonFinite || why == FrameFault::kImplausible;
  m.valid = false;
  m.new_target = false;
  sh.measurement.write(m);
}

void Deployment::Impl::process_frame(Shared& sh, TipStep& step, const data::SourceFrame& f,
                                     Measurement& m, RunLog& log, FrameStat& st) {
  st.t_capture_s = m.t_capture_s;
  const TipResult tip = faults.empty() ? step.process(f) : faults.process(step, f, m.t_capture_s);
  log.gated_frames += tip.gated;
  st.seg_ms = tip.seg_ms;
  st.depth_ms = tip.depth_ms;
  st.tip_found = tip.found;
  if (tip.found) st.tip_u_px = tip.px.x, st.tip_v_px = tip.px.y;
  st.depth_m = tip.depth_m;
  score_against_truth(f, tip, st);
  m.has_pose = f.has_pose;
  m.T_base_ee = f.T_base_ee;
  m.new_target = false;
  const bool finite = std::isfinite(tip.px.x) && std::isfinite(tip.px.y) &&
                      std::isfinite(tip.depth_m) && tip.depth_m > 0.0;
  if (tip.implausible) {
    publish_invalid(sh, m, st, FrameFault::kImplausible, log);
  } else if (tip.found && !finite) {
    st.tip_found = false;
    publish_invalid(sh, m, st, FrameFault::kNonFinite, log);
  } else if (tip.found) {
    m.valid = true;
    m.tip_px = Vec2(tip.px.x, tip.px.y);
    m.depth_m = tip.depth_m;
    if (view) {
      const auto d =
          view->update(cv::Point2f(static_cast<float>(tip.px.x), static_cast<float>(tip.px.y)));
      if (d.valid) {
        m.target_px = Vec2(d.target_px.x, d.target_px.y);
        m.new_target = d.new_target;
        log.new_targets += d.new_target;
      }
    }
    m.target_depth_m = cfg.depth_rule == DepthRule::kInterval
                           ? planning::target_depth_m(tip.depth_m, depth_rule)
                           : cfg.target_depth_m;
    sh.measurement.write(m);
  } else {
    ++log.no_tip_frames;  // nothing published: the control side sees the age grow
  }
  const bool found = tip.found && finite;
  if (udp) {
    const robot::TipPacket packet = tip_packet(m, found, cfg.recorded());
    log.udp_malformed += faults.send_udp_burst(*udp, packet, m.t_capture_s);
    udp->send(packet) ? ++log.udp_sent : ++log.udp_failed;
  }
  // Annotated frames: the video (optional), the first and the latest (report figures).
  cv::Mat bgr;
  cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
  draw_annotation(bgr, m, found, m.t_capture_s, f.true_depth_m);
  if (video.isOpened()) video.write(bgr);
  if (log.first_frame.empty()) log.first_frame = bgr;
  log.last_frame = bgr;
}

void Deployment::Impl::perception_loop(Shared& sh, RunLog& log, std::string& error,
                                       const std::function<void(const FrameStat&)>& frame_done) {
  try {
    TipStepOptions to = TipStepOptions::online(cfg.tip_gate_px, {cam.width, cam.height});
    to.track.rule = cfg.tip_rule;
    to.gt_mask = cfg.masks == MaskSource::kGroundTruth;
    to.gt_depth = cfg.gt_depth();
    to.concurrent_depth = !cfg.sequential_depth;
    to.field_stop_frames = cfg.field_stop_frames;
    TipStep step(to, seg ? &*seg : nullptr, depth.get());
    step.warm_up({cam.width, cam.height});
    log.depth_beside_segmenter = step.concurrent();
    const double rate = cfg.recorded() ? source->nominal_rate_hz() : cfg.camera_rate_hz;
    const bool live = !cfg.recorded();
    long slots = 0;  // frame slots passed: taken or skipped (not for a live camera)
    RobotSnapshot snap;
    bool have_snap = false;
    Measurement m;
    m.target_px = fixed_target_px;
    m.target_depth_m = cfg.target_depth_m;
    data::SourceFrame f;
    cv::Mat previous;  // a live camera's last picture: the very same one again means frozen
    while (!sh.stop.load()) {
      if (sh.robot_state.read(snap)) have_snap = true;
      // A live camera sets the pace itself: grab() waits for its next frame.
      const long due = camera || !have_snap ? 0 : frames_due(snap.time_s, rate);
      if (!have_snap || (!camera && due <= slots)) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        continue;
      }
      // Latest-frame policy: camera frames that arrived while we were busy are skipped (a live
      // camera counts them itself, below).
      const long behind = camera ? 0 : due - slots - 1;
      log.camera_frames += camera ? 0 : behind + 1;
      log.missed_frames += behind;
      slots = camera ? 0 : due;
      bool ended = false;
      if (cfg.recorded())  // a recording has every frame: pass over the ones we are behind on
        for (long i = 0; i < behind && !ended; ++i) ended = !source->skip();
      const auto t0 = Clock::now();
      ended = ended || !source->grab({snap.time_s, snap.T_base_ee}, f);
      m.frame += 1;
      m.t_capture_s = snap.time_s;
      FrameStat st;
      if (camera && ended) {
        const data::CameraStats cs = camera->stats();
        if (!cs.connected) {  // gone for good (no reconnects): end the run, with the reason
          log.camera_end = cs.last_error.empty() ? "disconnected" : cs.last_error;
          sh.source_ended = true;
          break;
        }
      } else if (camera) {
        // The capture stamp (host monotonic) onto the robot clock: the robot time now, less the
        // frame's age.
        if (sh.robot_state.read(snap)) m.t_capture_s = snap.time_s;
        m.t_capture_s -= data::capture_age_s(f);
        st.host_stamp_s = f.stamp_s;
        st.source_frame = f.index;
        log.missed_frames += f.index - log.camera_frames;  // captured, never grabbed
        log.camera_frames = f.index + 1;
      }
      st.t_capture_s = m.t_capture_s;
      if (!ended && cfg.recorded()) st.source_frame = f.index;
      if (ended && !live) {
        sh.source_ended = true;
        break;
      }
      if (ended) {  // a live camera does not end: it failed this frame; try again at the next
        publish_invalid(sh, m, st, FrameFault::kCameraError, log);
      } else if (live && !previous.empty() && previous.size == f.rgb.size &&
                 cv::norm(previous, f.rgb, cv::NORM_INF) == 0.0) {
        publish_invalid(sh, m, st, FrameFault::kFrozen, log);
      } else {
        if (live) f.rgb.copyTo(previous);
        const double grab_ms = ms_since(t0);
        process_frame(sh, step, f, m, log, st);
        st.grab_ms = grab_ms;
      }
      // A live camera's latency runs from the frame's capture (grab() waits for the next one).
      st.latency_ms = camera && !ended ? 1e3 * data::capture_age_s(f) : ms_since(t0);
      st.target_u_px = m.target_px.x();
      st.target_v_px = m.target_px.y();
      st.target_depth_m = m.target_depth_m;
      {
        const std::lock_guard<std::mutex> lock(sh.frames_mutex);
        log.frames.push_back(st);
      }
      if (frame_done) frame_done(st);
      if (step.field_stop_fitted() && !log.field_stop_fitted) {
        log.field_stop_fitted = true;
        log.field_stop = step.field_stop();
      }
      sh.frames_done.fetch_add(1 + behind, std::memory_order_release);
    }
  } catch (const data::DataError& e) {  // a recording found malformed part way: bad input
    error = e.what();
    log.failure_is_bad_input = true;
    sh.perception_failed = true;
  } catch (const std::exception& e) {
    error = e.what();
    sh.perception_failed = true;
  }
}

// Tick k without a robot state: nothing is commanded (a UR halts when speedl's t runs out). The
// record repeats the last one with a zero command, so the log has every tick. True when the link
// counts as lost (more than 25 ticks in a row, or disconnected): the run ends.
bool Deployment::Impl::record_missing_state(RunLog& log, long k, double dt, robot::BackendStatus bs,
                                            bool stopping, long consecutive_errors) {
  TickRecord& r = log.ticks[static_cast<std::size_t>(k)];
  ++log.backend_errors;
  if (k > 0) r = log.ticks[static_cast<std::size_t>(k - 1)];
  r.t = k > 0 ? r.t + dt : 0.0;
  r.cmd.setZero();
  r.req.setZero();
  r.backend_status = static_cast<int>(bs);
  r.events = kEventBackendError | (stopping ? kEventStopping : 0u);
  r.late = false;
  if (consecutive_errors <= 25 && bs != robot::BackendStatus::kDisconnected) return false;
  log.stop_reason = std::string("backend: ") + robot::to_string(bs);
  log.failure = "robot link lost (" + std::string(robot::to_string(bs)) + ")";
  return true;
}

void Deployment::Impl::control_loop(Shared& sh, RunLog& log, ctl::ControlData& data,
                                    const std::atomic<int>* stop) {
  const double dt = backend->period_s();
  const auto wall_period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(dt / cfg.time_scale));
  auto next_wall = Clock::now();
  const bool lockstep = cfg.clock == ClockKind::kSimulated;
  const double frame_rate = cfg.recorded() ? source->nominal_rate_hz() : cfg.camera_rate_hz;
  Measurement latest, pending;  // lockstep: `pending` takes effect when the next frame is done
  bool have = false, has_pending = false;
  long frames_seen = 0;
  auto take = [&](const Measurement& m) {
    latest = m;
    have = true;
    if (dry && latest.has_pose) dry->set_pose(latest.T_base_ee);
  };
  robot::RobotState st;
  long consecutive_errors = 0;
  bool halted = false;  // ticks without a command went by: the arm is at rest (speedl's t ran out)
  double last_t = -std::numeric_limits<double>::infinity();
  bool stopping = false;  // ramping down to rest (stop request or failure), then the stop
  auto begin_stop = [&](const char* reason) {
    stopping = true;
    log.stop_reason = reason;  // once per run: the one string the control thread builds
  };
  long k = 0;
  const long n = cfg.ticks();
  const long cap = static_cast<long>(log.ticks.size());  // n plus the ramp's room
  for (; k < (stopping ? cap : n); ++k) {
    if (!stopping) {
      const int req = stop ? stop->load(std::memory_order_relaxed) : 0;
      if (req != 0) {
        log.stop_request = req;
        begin_stop("stop request");
      } else if (sh.perception_failed.load(std::memory_order_relaxed)) {
        begin_stop("perception failure");
      } else if (sh.sink_failed.load(std::memory_order_relaxed)) {
        begin_stop("log writer failure");
      } else if (sh.source_ended.load(std::memory_order_relaxed)) {
        log.stop_reason = camera ? "camera stream ended" : "end of recording";
        break;
      }
    }
    TickRecord& r = log.ticks[static_cast<std::size_t>(k)];
    const robot::BackendStatus bs = backend->read_state(st);
    bool end = false;
    if (bs != robot::BackendStatus::kOk) {
      halted = true;
      end = record_missing_state(log, k, dt, bs, stopping, ++consecutive_errors);
    } else {
      consecutive_errors = 0;
      if (halted) data.limiter.restart_ramp();  // ramp up from rest, not from the last command
      halted = false;
      std::uint32_t events = stopping ? kEventStopping : 0u;
      if (!(st.time_s > last_t) && !stopping) {
        // Every age the watchdog sees is a difference of robot times: with the clock going
        // backwards none can be trusted. Ramp down (as stale) and end the run.
        events |= kEventClockFault;
        begin_stop("robot clock fault");
        log.failure = "robot clock went backwards";
      }
      last_t = st.time_s;
      sh.robot_state.write({st.time_s, st.T_base_ee});
      if (!lockstep) {
        if (sh.measurement.read(pending)) take(pending);
      } else {
        if (!stopping) wait_for_frames(sh, st.time_s, frame_rate, stop);
        const long done = sh.frames_done.load(std::memory_order_acquire);
        if (done != frames_seen) {  // a frame was finished: the one before it takes effect
          frames_seen = done;
          if (has_pending) take(pending);
          has_pending = sh.measurement.read(pending);
        }
      }
      const auto t0 = Clock::now();
      ctl::TipMeasurement tm = ctl::TipMeasurement::none(control.servo.camera);
      if (have && !latest.valid) events |= kEventMeasurementInvalid;
      if (have && latest.valid && !stopping) {
        tm.tip_px = latest.tip_px;
        tm.tip_depth_m = latest.depth_m;
        tm.target_px = latest.target_px;
        tm.target_depth_m = latest.target_depth_m;
        tm.age_s = st.time_s - latest.t_capture_s;
      }
      const ctl::ControlOutput out =
          ctl::control_period(control, data, {st.T_base_ee, st.q_rad, dt}, tm);
      const robot::BackendStatus cb = backend->command_twist(out.safety.twist_base_ee);
      r.tick_us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      // The simulator's ground truth of the tool (closed-form script: no allocation).
      const Vec3 truth =
          scene ? sim::tool_reference_point(sim::phantom_tool_at(*scene, cfg.script, st.time_s))
                : Vec3::Constant(NAN);
      record_control_period(control, out, data, tm, st.time_s, st.q_rad, st.T_base_ee, truth, r);
      r.backend_status = static_cast<int>(cb);
      r.frame = have ? latest.frame : 0;
      r.events = events;
      r.late = false;
      // At rest after a stop request: the backend's stop follows.
      end = stopping && out.safety.twist_base_ee.isZero(0.0);
      if (cb == robot::BackendStatus::kNotRunning) {
        // The robot controller stopped the arm (robot mode not RUNNING or safety mode not NORMAL:
        // a protective or emergency stop, the arm powered off) and refuses motion: it stays
        // stopped until a person clears it, so the run ends here.
        events |= kEventBackendError;
        r.events = events;
        r.cmd.setZero();  // refused: nothing reached the arm
        log.stop_reason = "robot not running";
        log.failure = "robot not running (protective or emergency stop, or the arm not powered)";
        end = true;
      }
    }
    const bool pace = !backend->paces_itself() && !lockstep;
    if (pace) {
      next_wall += wall_period;
      const auto now = Clock::now();
      if (now > next_wall + wall_period) {
        r.late = true;  // more than a period behind: do not try to catch up in a burst
        ++log.late_ticks;
        next_wall = now;
      }
    }
    sh.ticks_done.store(k + 1, std::memory_order_release);  // the record is complete
    if (end) {
      ++k;
      break;
    }
    if (pace) std::this_thread::sleep_until(next_wall);
  }
  sh.ticks_done.store(k, std::memory_order_release);
  backend->stop();
  sh.stop = true;
}

RunLog Deployment::run(const std::function<void(long, long)>& progress) {
  RunHooks hooks;
  hooks.progress = progress;
  return run(hooks);
}

RunLog Deployment::run(const RunHooks& hooks) {
  Impl& d = *impl_;
  const auto wall0 = Clock::now();
  RunLog log;
  const long total = d.cfg.ticks();
  log.ticks.resize(static_cast<std::size_t>(total + ramp_ticks(d.cfg.limits, period_s())));
  Shared sh;
  ctl::ControlData data(d.cfg.limits);
  std::string error;
  // The perception thread fills the frame fields of `log`, the control thread the tick fields;
  // neither touches the other's. This thread streams the completed records to the sink (ticks
  // below ticks_done, frames under the mutex) and reads the rest after the joins.
  const TickRecord* ticks = log.ticks.data();
  std::size_t ticks_sent = 0, frames_sent = 0;
  std::vector<FrameStat> new_frames;
  std::string sink_error;
  auto stream = [&] {
    if (!hooks.sink || !sink_error.empty()) return;
    try {
      const auto done = static_cast<std::size_t>(sh.ticks_done.load(std::memory_order_acquire));
      if (done > ticks_sent) hooks.sink->ticks(ticks + ticks_sent, done - ticks_sent);
      ticks_sent = std::max(ticks_sent, done);
      {
        const std::lock_guard<std::mutex> lock(sh.frames_mutex);
        new_frames.assign(log.frames.begin() + static_cast<long>(frames_sent), log.frames.end());
        frames_sent = log.frames.size();
      }
      if (!new_frames.empty()) hooks.sink->frames(new_frames.data(), new_frames.size());
      hooks.sink->flush();
    } catch (const std::exception& e) {  // e.g. disk full: stop the arm, the log is not kept
      sink_error = e.what();
      sh.sink_failed = true;
    }
  };
  std::thread perception([&] { d.perception_loop(sh, log, error, hooks.frame_done); });
  std::thread control([&] { d.control_loop(sh, log, data, hooks.stop); });
  auto last_flush = Clock::now();
  while (!sh.stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (hooks.progress) hooks.progress(std::min(sh.ticks_done.load(), total), total);
    if (std::chrono::duration<double>(Clock::now() - last_flush).count() >= hooks.flush_period_s) {
      stream();
      last_flush = Clock::now();
    }
  }
  control.join();
  sh.stop = true;
  perception.join();
  stream();
  log.ticks.resize(static_cast<std::size_t>(sh.ticks_done.load()));
  if (!error.empty()) log.failure = "perception: " + error;
  if (!sink_error.empty()) {
    log.failure = "log writer: " + sink_error;
    log.failure_is_bad_input = false;
  }
  if (log.ticks.empty()) throw std::runtime_error("no control tick ran (" + log.stop_reason + ")");
  log.safety_fault = ctl::to_string(data.limiter.fault());
  log.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  return log;
}

}  // namespace lapfov::runtime
