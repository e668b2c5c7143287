// lapfov_ros: the deploy pipeline (runtime::Deployment: perception, view generator, controller,
// safety limiter) as a ROS 1 node (docs/ros.md). Frames from an image topic (raw or compressed)
// with its CameraInfo, the flange pose T_base_ee from tf2 (or a PoseStamped topic); publishes the
// tip (PointStamped in the camera frame, and its pixel), the target, the tip depth, the
// misorientation, the limited twist command (TwistStamped, --mode full) and diagnostics.
// --mode perception is the paper's split: the ROS side owns the controller. Every deploy flag
// and deploy's YAML files apply (--config); the node's own flags are the ROS ones below.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TwistStamped.h>
#include <ros/master.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <CLI/CLI.hpp>

#include "bag_import.hpp"
#include "deploy_options.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/control/ur5.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/pushed_camera.hpp"
#include "lapfov/robot/dry_robot.hpp"
#include "lapfov/robot/latest_value.hpp"
#include "lapfov/runtime/deployment.hpp"
#include "ros_convert.hpp"

namespace rt = lapfov::runtime;
namespace core = lapfov::core;

namespace {

constexpr char kAbout[] =
    R"(lapfov_ros: the deploy pipeline as a ROS 1 node (docs/ros.md). Subscribes --image-topic
(raw, or its /compressed with --transport compressed) and its CameraInfo, reads T_base_ee from
tf2 (--base-frame -> --ee-frame) or --pose-topic, and publishes on ~tip, ~tip_pixel, ~target,
~tip_depth, ~misorientation_deg, ~cmd_twist (--mode full) and /diagnostics. Takes every deploy
flag and deploy's YAML files (--config); --calibration gives T_ee_cam (K comes from CameraInfo).
Runs until --duration, SIGINT/SIGTERM or ROS shutdown; writes OUT/report.json.)";

enum class Mode { kFull, kPerception };
constexpr const char* kModeNames[] = {"full", "perception"};

struct Options : lapfov::deploy::DeployOptions {
  Options() {
    c.duration_s = 600.0;  // a node runs until it is stopped: the run log's cap
    c.limits.stale_after_s = rt::kDeployStaleAfterS;
    out_dir = "out/lapfov_ros";
  }
  std::string mode = "full", transport = "raw";
  std::string image_topic = "/camera/image_raw", camera_info_topic;
  std::string base_frame = "base", ee_frame = "tool0", pose_topic, joint_topic;
  std::string camera_frame;  // empty: the CameraInfo's frame_id
  double wait_s = 10.0, pose_timeout_s = 0.1;
};

// The arm behind the ROS side's robot driver: its pose from tf2 (the newest base -> ee; one older
// than --pose-timeout is no state, and 25 ticks without one end the run as a lost link), its
// joints from a JointState topic where given (else zero, as deploy's dry runs), its clock the ROS
// clock; each limited twist is published as a TwistStamped for the driver. The control tick only
// reads and writes latest-value buffers: the tf2 lookups (a lock shared with the listener, string
// keys) and the publishing (serialization) run on the arm's own thread at twice the tick rate.
class RosArm final : public lapfov::robot::RobotBackend {
 public:
  RosArm(const tf2_ros::Buffer& tf, const Options& o, ros::Publisher cmd, double period_s,
         lapfov::robot::LatestValue<core::Vec6>& joints)
      : tf_(tf),
        base_(o.base_frame),
        ee_(o.ee_frame),
        cmd_(std::move(cmd)),
        period_(period_s),
        joints_(joints),
        max_age_s_(o.pose_timeout_s),
        t0_(ros::Time::now()),
        io_([this] { io_loop(); }) {}
  ~RosArm() override {
    quit_ = true;
    io_.join();
    core::Vec6 v;
    if (commands_.read(v)) publish(v);  // the last command (the stop) is not lost
  }
  const char* name() const noexcept override { return "ros"; }
  lapfov::robot::BackendStatus read_state(lapfov::robot::RobotState& s) noexcept override {
    pose_.read(latest_);  // keeps the last sample when no newer one came
    joints_.read(q_);
    const ros::Time now = ros::Time::now();
    // A stamp of 0: a static chain, always current.
    if (!latest_.valid || (latest_.stamp_s > 0.0 && now.toSec() - latest_.stamp_s > max_age_s_))
      return lapfov::robot::BackendStatus::kTimeout;
    s.T_base_ee = latest_.T;
    s.time_s = (now - t0_).toSec();
    s.q_rad = q_;
    return lapfov::robot::BackendStatus::kOk;
  }
  lapfov::robot::BackendStatus command_twist(const core::Vec6& v) noexcept override {
    commands_.write(v);
    return lapfov::robot::BackendStatus::kOk;
  }
  void stop() noexcept override { command_twist(core::Vec6::Zero()); }
  bool paces_itself() const noexcept override { return false; }
  double period_s() const noexcept override { return period_; }

 private:
  struct PoseSample {
    core::Mat4 T = core::Mat4::Identity();
    double stamp_s = 0.0;
    bool valid = false;
  };
  void publish(const core::Vec6& v) {
    geometry_msgs::TwistStamped m;
    m.header.stamp = ros::Time::now();
    m.header.frame_id = base_;
    m.twist.linear.x = v(0);
    m.twist.linear.y = v(1);
    m.twist.linear.z = v(2);
    m.twist.angular.x = v(3);
    m.twist.angular.y = v(4);
    m.twist.angular.z = v(5);
    cmd_.publish(m);
  }
  void io_loop() {
    const auto half = std::chrono::duration<double>(period_ / 2.0);
    while (!quit_) {
      try {
        const geometry_msgs::TransformStamped t = tf_.lookupTransform(base_, ee_, ros::Time(0));
        pose_.write({lapfov::ros1::to_mat4(t.transform), t.header.stamp.toSec(), true});
      } catch (...) {  // none yet, or a broken chain: the tick sees the last sample age
      }
      core::Vec6 v;
      if (commands_.read(v)) try {
          publish(v);
        } catch (...) {  // ros shutting down: the driver's own timeout stops the arm
        }
      std::this_thread::sleep_for(half);
    }
  }

  const tf2_ros::Buffer& tf_;
  std::string base_, ee_;
  ros::Publisher cmd_;
  double period_;
  lapfov::robot::LatestValue<core::Vec6>& joints_;  // written by the JointState callback
  double max_age_s_;
  ros::Time t0_;
  lapfov::robot::LatestValue<PoseSample> pose_;      // io thread -> tick
  lapfov::robot::LatestValue<core::Vec6> commands_;  // tick -> io thread
  PoseSample latest_;                                // the tick's own
  core::Vec6 q_ = core::Vec6::Zero();
  std::atomic<bool> quit_{false};
  std::thread io_;  // last: starts once everything above exists
};

// The run's streamed records: the newest misorientation and the diagnostics, at each flush.
class RosDiagnostics final : public rt::RunLogSink {
 public:
  RosDiagnostics(ros::NodeHandle& nh, ros::NodeHandle& pnh, bool controller)
      : mis_(pnh.advertise<std_msgs::Float64>("misorientation_deg", 10)),
        diag_(nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10)),
        controller_(controller) {}
  void ticks(const rt::TickRecord* first, std::size_t n) override {
    if (n == 0) return;
    ticks_ += static_cast<long>(n);
    last_ = first[n - 1];
    for (std::size_t i = 0; i < n; ++i) late_ += first[i].late;
  }
  void frames(const rt::FrameStat* first, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) {
      ++frames_;
      found_ += first[i].tip_found;
      faults_ += first[i].fault != 0;
    }
  }
  void flush() override {
    if (controller_ && ticks_ > 0 && std::isfinite(last_.mis_deg)) {
      std_msgs::Float64 m;
      m.data = last_.mis_deg;
      mis_.publish(m);
    }
    diagnostic_msgs::DiagnosticArray a;
    a.header.stamp = ros::Time::now();
    diagnostic_msgs::DiagnosticStatus s;
    s.name = "lapfov_ros: pipeline";
    s.hardware_id = "lapfov";
    s.level = faults_ > 0 ? diagnostic_msgs::DiagnosticStatus::WARN
                          : diagnostic_msgs::DiagnosticStatus::OK;
    s.message = faults_ > 0 ? "frames refused (see fault counts)" : "running";
    auto kv = [&](const std::string& k, double v) {
      diagnostic_msgs::KeyValue p;
      p.key = k;
      p.value = std::to_string(v);
      s.values.push_back(p);
    };
    kv("frames_processed", static_cast<double>(frames_));
    kv("frames_with_tip", static_cast<double>(found_));
    kv("frames_refused", static_cast<double>(faults_));
    kv("control_ticks", static_cast<double>(ticks_));
    kv("late_ticks", static_cast<double>(late_));
    kv("misorientation_deg", last_.mis_deg);
    a.status.push_back(s);
    diag_.publish(a);
  }

 private:
  ros::Publisher mis_, diag_;
  bool controller_;
  long ticks_ = 0, late_ = 0, frames_ = 0, found_ = 0, faults_ = 0;
  rt::TickRecord last_;
};

void add_options(CLI::App& app, Options& o) {
  lapfov::deploy::add_deploy_options(app, o);
  lapfov::app::add_option_rows(
      app, {{"--mode", &o.mode,
             "full (controller + limiter, ~cmd_twist for the robot driver) | perception (tip, "
             "target and depth only: the ROS side owns the controller)"},
            {"--image-topic", &o.image_topic, "sensor_msgs/Image topic"},
            {"--transport", &o.transport,
             "raw (--image-topic) | compressed (--image-topic/compressed, CompressedImage)"},
            {"--camera-info-topic", &o.camera_info_topic,
             "sensor_msgs/CameraInfo (default: the image topic's folder + /camera_info)"},
            {"--base-frame", &o.base_frame, "tf: robot base frame"},
            {"--ee-frame", &o.ee_frame, "tf: flange (tool0) frame"},
            {"--pose-topic", &o.pose_topic,
             "geometry_msgs/PoseStamped of the flange in the base frame instead of tf"},
            {"--joint-topic", &o.joint_topic,
             "sensor_msgs/JointState (UR joint names) for the limiter's joint checks; empty: zero, "
             "as deploy's dry runs"},
            {"--camera-frame", &o.camera_frame,
             "frame_id of ~tip and ~target (default: the CameraInfo's)"},
            {"--wait", &o.wait_s, "wait this long for CameraInfo and the first pose [s]"},
            {"--pose-timeout", &o.pose_timeout_s,
             "--mode full: a newest pose older than this is no robot state; 25 control ticks in a "
             "row without one end the run (robot link lost) [s]"}});
}

geometry_msgs::PointStamped camera_point(const core::PinholeCamera& cam, double u, double v,
                                         double depth, const std_msgs::Header& h) {
  geometry_msgs::PointStamped p;
  p.header = h;
  p.point.x = (u - cam.cx) / cam.fx * depth;
  p.point.y = (v - cam.cy) / cam.fy * depth;
  p.point.z = depth;
  return p;
}

int run(const Options& o) {
  const Mode mode = core::enum_parse<Mode>(o.mode, kModeNames, "--mode");
  if (o.transport != "raw" && o.transport != "compressed")
    throw std::invalid_argument("--transport must be raw|compressed, got '" + o.transport + "'");
  if (o.calibration.empty())
    throw std::invalid_argument("--calibration (a YAML with T_ee_cam) is required");
  if (o.source != "sim" || !o.c.input.empty())
    throw std::invalid_argument("--source / --input: the node's frames come from --image-topic");
  rt::DeployConfig c = lapfov::deploy::to_deploy_config(o);
  if (mode == Mode::kFull && c.backend != rt::BackendKind::kSim)
    throw std::invalid_argument(
        "--mode full drives the arm through ~cmd_twist: --backend must stay sim (udp: use "
        "--mode perception)");
  if (!(o.wait_s > 0)) throw std::invalid_argument("--wait must be > 0");
  if (!(o.pose_timeout_s > 0)) throw std::invalid_argument("--pose-timeout must be > 0");
  c.source = rt::SourceKind::kCamera;
  c.input = o.image_topic;
  const std::atomic<int>& signal_stop = lapfov::deploy::install_stop_signals();

  // roscpp would retry a missing master for ever: wait --wait s for it, then say so.
  for (const auto t0 = std::chrono::steady_clock::now(); !ros::master::check();) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(o.wait_s))
      throw std::runtime_error("no ROS master at " + ros::master::getURI() + " within " +
                               std::to_string(o.wait_s) + " s (roscore; ROS_MASTER_URI)");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ros::NodeHandle nh, pnh("~");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  // CameraInfo first: the camera's K and size.
  const std::string info_topic = o.camera_info_topic.empty()
                                     ? lapfov::ros1::camera_info_topic_of(o.image_topic)
                                     : o.camera_info_topic;
  const sensor_msgs::CameraInfo::ConstPtr info =
      ros::topic::waitForMessage<sensor_msgs::CameraInfo>(info_topic, nh, ros::Duration(o.wait_s));
  if (!info)
    throw lapfov::data::DataError("no CameraInfo on " + info_topic + " within " +
                                  std::to_string(o.wait_s) + " s");
  const core::PinholeCamera cam = lapfov::ros1::camera_from_info(*info, info_topic);
  lapfov::data::Calibration& cal = *c.calibration;
  if ((cal.image_width && cal.image_width != cam.width) ||
      (cal.image_height && cal.image_height != cam.height))
    throw lapfov::data::DataError("--calibration is for " + std::to_string(cal.image_width) + "x" +
                                  std::to_string(cal.image_height) + " frames, " + info_topic +
                                  " says " + std::to_string(cam.width) + "x" +
                                  std::to_string(cam.height));
  cal.K = cam.K();  // the camera driver's intrinsics; T_ee_cam stays the calibration's
  cal.image_width = cam.width;
  cal.image_height = cam.height;
  std::string camera_frame = o.camera_frame.empty() ? info->header.frame_id : o.camera_frame;

  // Poses: tf2 (a listener), or a PoseStamped topic fed into the same buffer.
  tf2_ros::Buffer tf(ros::Duration(30.0));
  std::unique_ptr<tf2_ros::TransformListener> listener;
  ros::Subscriber pose_sub, joint_sub, image_sub;
  if (o.pose_topic.empty()) {
    listener = std::make_unique<tf2_ros::TransformListener>(tf, nh);
  } else {
    pose_sub = nh.subscribe<geometry_msgs::PoseStamped>(
        o.pose_topic, 50, [&](const geometry_msgs::PoseStamped::ConstPtr& p) {
          geometry_msgs::TransformStamped t;
          t.header = p->header;
          t.header.frame_id = o.base_frame;
          t.child_frame_id = o.ee_frame;
          try {
            t.transform = lapfov::ros1::to_transform(lapfov::ros1::to_mat4(p->pose));
          } catch (const lapfov::data::DataError& e) {  // skipped: the pose before it stays
            ROS_WARN_THROTTLE(1.0, "%s: %s", o.pose_topic.c_str(), e.what());
            return;
          }
          tf.setTransform(t, o.pose_topic);
        });
  }
  lapfov::robot::LatestValue<core::Vec6> joints(core::Vec6::Zero());
  if (!o.joint_topic.empty())
    joint_sub = nh.subscribe<sensor_msgs::JointState>(
        o.joint_topic, 10, [&](const sensor_msgs::JointState::ConstPtr& js) {
          if (js->position.size() < 6) return;
          core::Vec6 q;
          for (int j = 0; j < 6; ++j) q(j) = js->position[static_cast<std::size_t>(j)];
          joints.write(q);  // one subscription's callbacks never run concurrently
        });
  std::string why;
  if (!tf.canTransform(o.base_frame, o.ee_frame, ros::Time(0), ros::Duration(o.wait_s), &why))
    throw lapfov::data::DataError("no pose " + o.base_frame + " -> " + o.ee_frame + " within " +
                                  std::to_string(o.wait_s) + " s (" +
                                  (o.pose_topic.empty() ? "tf" : o.pose_topic) + "): " + why);

  // Frames: pushed by the image callback, each with its pose at its stamp.
  auto pushed = std::make_unique<lapfov::data::PushedCamera>(
      cv::Size(cam.width, cam.height), c.camera_rate_hz, "ros " + o.image_topic);
  lapfov::data::PushedCamera& camera = *pushed;
  constexpr std::size_t kRing = 1024;
  std::vector<std_msgs::Header> headers(kRing);  // by frame index: the stamp to publish with
  std::mutex headers_mutex;
  std::atomic<long> frames_in{0}, bad_frames{0};
  auto on_frame = [&](const std_msgs::Header& h, cv::Mat rgb) {
    lapfov::data::SourceFrame f;
    f.rgb = std::move(rgb);
    // The capture stamp onto the host monotonic clock: now, less the message's age.
    f.stamp_s = lapfov::data::monotonic_s() - std::max(0.0, (ros::Time::now() - h.stamp).toSec());
    try {
      f.T_base_ee =
          lapfov::ros1::to_mat4(tf.lookupTransform(o.base_frame, o.ee_frame, h.stamp).transform);
      f.has_pose = true;
    } catch (const tf2::TransformException&) {
      f.has_pose = false;  // the control side then uses the newest pose
    }
    {
      const std::lock_guard<std::mutex> lock(headers_mutex);
      headers[static_cast<std::size_t>(frames_in.load()) % kRing] = h;
      camera.push(f);
      ++frames_in;
    }
  };
  // Raw or compressed: the message's picture as RGB, then on_frame. An unreadable message is
  // skipped (counted, warned about).
  auto subscribe = [&](auto decode, const std::string& topic, auto tag) {
    using Msg = typename decltype(tag)::element_type;
    image_sub = nh.subscribe<Msg>(topic, 2, [&, decode](const typename Msg::ConstPtr& m) {
      try {
        on_frame(m->header, decode(*m, o.image_topic));
      } catch (const std::exception& e) {
        ++bad_frames;
        ROS_WARN_THROTTLE(5.0, "lapfov_ros: %s", e.what());
      }
    });
  };
  if (o.transport == "raw")
    subscribe(lapfov::ros1::image_to_rgb, o.image_topic, sensor_msgs::Image::Ptr());
  else
    subscribe(lapfov::ros1::compressed_to_rgb, o.image_topic + "/compressed",
              sensor_msgs::CompressedImage::Ptr());

  ros::Publisher tip_pub = pnh.advertise<geometry_msgs::PointStamped>("tip", 10),
                 tip_px_pub = pnh.advertise<geometry_msgs::PointStamped>("tip_pixel", 10),
                 target_pub = pnh.advertise<geometry_msgs::PointStamped>("target", 10),
                 depth_pub = pnh.advertise<std_msgs::Float64>("tip_depth", 10),
                 cmd_pub = pnh.advertise<geometry_msgs::TwistStamped>("cmd_twist", 10);
  rt::FrontEnd front;
  front.camera = std::move(pushed);
  if (mode == Mode::kFull) {
    front.backend = std::make_unique<RosArm>(tf, o, cmd_pub, 1.0 / c.rate_hz, joints);
  } else {  // the local controller runs dry, on the frames' poses, placed where the arm stands
    const geometry_msgs::TransformStamped t0 =
        tf.lookupTransform(o.base_frame, o.ee_frame, ros::Time(0));
    front.backend = std::make_unique<lapfov::robot::DryRobot>(lapfov::ros1::to_mat4(t0.transform),
                                                              1.0 / c.rate_hz);
  }
  rt::Deployment dep(c, std::move(front));

  RosDiagnostics diagnostics(nh, pnh, mode == Mode::kFull);
  rt::RunHooks hooks;
  hooks.sink = &diagnostics;
  hooks.flush_period_s = 0.1;
  hooks.frame_done = [&](const rt::FrameStat& st) {
    if (st.source_frame < 0) return;  // no frame (a timeout): nothing to publish
    std_msgs::Header h;
    {
      const std::lock_guard<std::mutex> lock(headers_mutex);
      h = headers[static_cast<std::size_t>(st.source_frame) % kRing];
    }
    h.frame_id = camera_frame;
    if (std::isfinite(st.target_u_px))
      target_pub.publish(camera_point(cam, st.target_u_px, st.target_v_px, st.target_depth_m, h));
    if (!st.tip_found || st.fault != 0) return;
    tip_pub.publish(camera_point(cam, st.tip_u_px, st.tip_v_px, st.depth_m, h));
    geometry_msgs::PointStamped px;
    px.header = h;
    px.point.x = st.tip_u_px;
    px.point.y = st.tip_v_px;
    tip_px_pub.publish(px);
    std_msgs::Float64 d;
    d.data = st.depth_m;
    depth_pub.publish(d);
  };
  // A stop: SIGINT / SIGTERM, or ROS shutting the node down (rosnode kill, the master's request).
  std::atomic<int> stop{0};
  std::atomic<bool> done{false};
  std::thread watch([&] {
    while (!done.load()) {
      if (const int s = signal_stop.load()) stop = s;
      if (!ros::ok()) stop = SIGTERM;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  hooks.stop = &stop;
  std::cerr << "lapfov_ros: " << o.mode << " mode, " << o.image_topic << " (" << o.transport << ", "
            << cam.width << "x" << cam.height << "), poses "
            << (o.pose_topic.empty() ? "tf " + o.base_frame + " -> " + o.ee_frame : o.pose_topic)
            << ", target " << dep.target_description() << ", " << c.rate_hz << " Hz\n";
  rt::RunLog log;
  try {
    log = dep.run(hooks);
  } catch (...) {
    done = true;
    watch.join();
    throw;
  }
  done = true;
  watch.join();
  image_sub.shutdown();
  camera.close("node stopped");
  const nlohmann::json summary = rt::deploy_summary_json(dep, log);
  std::filesystem::create_directories(o.out_dir);
  std::ofstream(o.out_dir + "/report.json") << summary.dump(2) << "\n";
  std::cout << "lapfov_ros: " << log.frames.size() << " frames processed of " << frames_in.load()
            << " received (" << bad_frames.load() << " unreadable), " << log.ticks.size()
            << " control ticks, stop: " << log.stop_reason << " -> " << o.out_dir
            << "/report.json\n";
  spinner.stop();
  if (!log.failure.empty()) throw std::runtime_error(log.failure);
  return log.stop_request != 0 && log.stop_request != SIGTERM ? 128 + log.stop_request : 0;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "lapfov_ros", ros::init_options::NoSigintHandler);
  return lapfov::app::tool_main<Options>(argc, argv, {"lapfov_ros", kAbout}, add_options, run);
}
