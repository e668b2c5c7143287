// The ROS 1 front end against the real middleware (docs/ros.md): a bag written here with the
// rosbag C++ API (phantom frames, poses from an analytic flange path) imports with each image's
// pose interpolated at its stamp; a bag written by Debian's python3-rosbag (an independent
// client) from a synth_phantom file imports into a sequence that warp_check scores exactly as the
// file itself; bad bags are one clear error each; and lapfov_ros, fed a bag's frames at the
// camera rate through a ROS master this test starts on a loopback port, publishes the tips
// deploy measures on the same frames and commands within the safety limits.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TwistStamped.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/image_encodings.h>
#include <tf2_msgs/TFMessage.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../common/run_tool.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/control/ur5.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/sim/scenario.hpp"
#include "ros_convert.hpp"

namespace lapfov::testing {
namespace {

constexpr double kBag0 = 1000.0;  // the bags' clock at t = 0 [s]
constexpr double kRate = 15.0;    // camera rate [Hz]

// The analytic flange path of the C++ bag: the scope pivots about its trocar (deploy's
// --insertion, 0.08 m behind the start view's lens) at 0.04 rad/s about a tilted axis, as an arm
// under RCM control moves it.
core::Mat4 flange_at(const core::Mat4& T0, const core::Mat4& T_ee_cam, double t) {
  const core::Mat4 C0 = T0 * T_ee_cam;
  const core::Vec3 trocar = core::transform_point(C0, core::Vec3(0, 0, -0.08));
  const core::Vec3 axis = (C0.block<3, 1>(0, 1) + 0.5 * C0.block<3, 1>(0, 0)).normalized();
  core::Mat4 R = core::Mat4::Identity();
  R.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.04 * t, axis).toRotationMatrix();
  R.topRightCorner<3, 1>() = trocar - R.topLeftCorner<3, 3>() * trocar;
  return R * C0 * core::inverse(T_ee_cam);
}

struct Phantom {
  sim::PhantomSceneOptions so;
  control::Ur5Model ur5;
  sim::PhantomScene scene;
  core::PinholeCamera cam;
  core::Mat4 T0;
  Phantom() : so(options()), scene(sim::make_phantom_scene(so, ur5)), cam(so.camera()) {
    T0 = scene.T_base_cam0 * core::inverse(so.T_ee_cam);
  }
  static sim::PhantomSceneOptions options() {
    sim::PhantomSceneOptions o;
    o.T_ee_cam = sim::default_T_ee_cam();
    return o;
  }
};

ros::Time bag_time(double t) {
  return ros::Time(kBag0 + t);
}

// The header of every message the test bags carry: its stamp and frame.
std_msgs::Header header(const ros::Time& stamp, const char* frame_id) {
  std_msgs::Header h;
  h.stamp = stamp;
  h.frame_id = frame_id;
  return h;
}

// An rgb8 (CV_8UC3) or 32FC1 (CV_32FC1) image message of `m`.
sensor_msgs::Image image_msg(const cv::Mat& m, const ros::Time& stamp) {
  sensor_msgs::Image msg;
  msg.header = header(stamp, "camera");
  msg.height = static_cast<unsigned>(m.rows);
  msg.width = static_cast<unsigned>(m.cols);
  msg.encoding = m.type() == CV_8UC3 ? sensor_msgs::image_encodings::RGB8
                                     : sensor_msgs::image_encodings::TYPE_32FC1;
  msg.step = static_cast<unsigned>(m.elemSize()) * msg.width;
  msg.data.assign(m.data, m.data + m.total() * m.elemSize());
  return msg;
}

sensor_msgs::CameraInfo info_msg(const core::PinholeCamera& cam, const ros::Time& stamp) {
  sensor_msgs::CameraInfo m;
  m.header = header(stamp, "camera");
  m.width = static_cast<unsigned>(cam.width);
  m.height = static_cast<unsigned>(cam.height);
  m.distortion_model = "plumb_bob";
  m.D.assign(5, 0.0);
  m.K = {cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1};
  return m;
}

tf2_msgs::TFMessage tf_msg(const core::Mat4& T, const ros::Time& stamp) {
  geometry_msgs::TransformStamped t;
  t.header = header(stamp, "base");
  t.child_frame_id = "tool0";
  t.transform = ros1::to_transform(T);
  tf2_msgs::TFMessage m;
  m.transforms.push_back(t);
  return m;
}

// The C++ bag: `frames` phantom frames at 15 Hz (rgb8 + 32FC1 GT depth + CameraInfo), /tf at
// 125 Hz from 0.05 s before the first frame to 0.05 s after the last.
void write_cpp_bag(const std::string& path, const Phantom& ph, int frames, bool png = false) {
  runtime::SimFrameSource render(ph.scene, {}, ph.cam, ph.so.T_ee_cam, kRate, 1);
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  const double t_end = (frames - 1) / kRate;
  for (int k = -6; k / 125.0 <= t_end + 0.05; ++k) {
    const double t = k / 125.0;
    bag.write("/tf", bag_time(t), tf_msg(flange_at(ph.T0, ph.so.T_ee_cam, t), bag_time(t)));
  }
  data::SourceFrame f;
  for (int i = 0; i < frames; ++i) {
    const double t = i / kRate;
    ASSERT_TRUE(render.grab({t, flange_at(ph.T0, ph.so.T_ee_cam, t)}, f));
    bag.write("/camera/camera_info", bag_time(t), info_msg(ph.cam, bag_time(t)));
    if (png) {  // sensor_msgs/CompressedImage, lossless
      sensor_msgs::CompressedImage c;
      c.header = image_msg(f.rgb, bag_time(t)).header;
      c.format = "rgb8; png compressed bgr8";
      cv::Mat bgr;
      cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
      cv::imencode(".png", bgr, c.data);
      bag.write("/camera/image_raw", bag_time(t), c);
    } else {
      bag.write("/camera/image_raw", bag_time(t), image_msg(f.rgb, bag_time(t)));
    }
    bag.write("/camera/depth", bag_time(t), image_msg(f.gt_depth, bag_time(t)));
  }
  bag.close();
}

void write_calibration(const std::string& path, const Phantom& ph) {
  std::ofstream y(path);
  y.precision(17);
  y << "K: [[" << ph.cam.fx << ", 0, " << ph.cam.cx << "], [0, " << ph.cam.fy << ", " << ph.cam.cy
    << "], [0, 0, 1]]\nimage_size: [" << ph.cam.width << ", " << ph.cam.height << "]\nT_ee_cam: [";
  for (int r = 0; r < 4; ++r) {
    y << (r ? ", [" : "[");
    for (int c = 0; c < 4; ++c) y << (c ? ", " : "") << ph.so.T_ee_cam(r, c);
    y << "]";
  }
  y << "]\n";
}

double warp_error(const std::string& h5, const std::string& out, const std::string& log) {
  const ToolRun w = run_command(bin("warp_check --data " + h5 + " -m 0 -n 8 --out " + out), log);
  EXPECT_EQ(w.code, 0) << w.output;
  if (w.code != 0) return NAN;
  return nlohmann::json::parse(std::ifstream(out + "/warp_check.json"))["mean_error_valid"]
      .get<double>();
}

class Ros : public DirTest {
 protected:
  Ros() : DirTest("lapfov_ros_") {}
  std::string import(const std::string& bag, const std::string& h5, const std::string& extra = "") {
    return bin("import_rosbag --bag " + bag + " --out " + h5 + " --calibration " + p("cal.yaml") +
               " " + extra);
  }
};

TEST_F(Ros, ImportsACppBagWithEachImagesPoseInterpolatedAtItsStamp) {
  const Phantom ph;
  write_calibration(p("cal.yaml"), ph);
  write_cpp_bag(p("a.bag"), ph, 12);
  const ToolRun r = run_command(import(p("a.bag"), p("a.h5"), "--depth-topic /camera/depth"),
                                p("i.log"), Capture::kStdoutAndStderr);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("12 frames (320x256, sensor_msgs/Image)"), std::string::npos) << r.output;
  const data::SequenceFile f(p("a.h5"));
  const data::SequenceMeta& m = f.meta("bag000");
  ASSERT_EQ(m.num_frames, 12);
  EXPECT_TRUE(m.has_depth);
  EXPECT_TRUE(m.dist.empty());
  EXPECT_LT((m.K - ph.cam.K()).norm(), 1e-9);
  EXPECT_LT((m.T_ee_cam - ph.so.T_ee_cam).norm(), 1e-12);
  double worst_m = 0, worst_rad = 0;
  for (int i = 0; i < 12; ++i) {
    const double t = f.timestamps("bag000")[static_cast<std::size_t>(i)] - kBag0;
    EXPECT_NEAR(t, i / kRate, 1e-6);
    const core::Mat4 truth = flange_at(ph.T0, ph.so.T_ee_cam, t),
                     got = f.poses("bag000")[static_cast<std::size_t>(i)];
    worst_m = std::max(worst_m, (got.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm());
    const Eigen::Matrix3d dR = got.topLeftCorner<3, 3>().transpose() * truth.topLeftCorner<3, 3>();
    worst_rad = std::max(worst_rad, Eigen::AngleAxisd(dR).angle());
  }
  // Between 8 ms samples of a 5 mm/s path the geodesic interpolation is exact to rounding.
  EXPECT_LT(worst_m, 1e-6);
  EXPECT_LT(worst_rad, 1e-6);
  std::cout << "[ros] C++ bag: interpolated poses within " << worst_m << " m, " << worst_rad
            << " rad of the analytic path\n";
  // The same frames as CompressedImage (PNG): the same sequence.
  write_cpp_bag(p("png.bag"), ph, 12, true);
  const ToolRun rc =
      run_command(import(p("png.bag"), p("png.h5")), p("c.log"), Capture::kStdoutAndStderr);
  ASSERT_EQ(rc.code, 0) << rc.output;
  EXPECT_NE(rc.output.find("sensor_msgs/CompressedImage"), std::string::npos) << rc.output;
  const data::SequenceFile fc(p("png.h5"));
  ASSERT_EQ(fc.meta("bag000").num_frames, 12);
  for (int i = 0; i < 12; i += 11)
    EXPECT_EQ(
        cv::norm(fc.read_frame("bag000", i).image, f.read_frame("bag000", i).image, cv::NORM_INF),
        0.0);
  // Pictures and poses belong together: the GT-depth warp error is small.
  const double e = warp_error(p("a.h5"), p("wc"), p("w.log"));
  EXPECT_LT(e, 0.13);
  std::cout << "[ros] C++ bag: warp_check mean error " << e << "\n";
}

TEST_F(Ros, ABagWrittenByPython3RosbagReprojectsAsSynthPhantomsOwnFile) {
  ASSERT_EQ(run_command(bin("synth_phantom sequences --out " + p("s.h5") +
                            " --num-sequences 1 --frames 12 --seed 7"),
                        p("s.log"))
                .code,
            0);
  const data::SequenceFile s(p("s.h5"));
  const std::string name = s.names().front();
  const data::SequenceMeta& m = s.meta(name);
  std::filesystem::create_directories(p("x"));
  {
    std::ofstream list(p("x/frames.txt"));
    list.precision(17);
    list << m.width << " " << m.height << " " << m.K(0, 0) << " " << m.K(1, 1) << " " << m.K(0, 2)
         << " " << m.K(1, 2) << "\n";
    for (int i = 0; i < m.num_frames; ++i) {
      const data::Frame fr = s.read_frame(name, i, data::FrameFields{true, false, false});
      list << kBag0 + i / kRate;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) list << " " << fr.T_base_ee(r, c);
      list << "\n";
      char n[32];
      std::snprintf(n, sizeof n, "%05d", i);
      std::ofstream(p("x/rgb_") + n + ".u8", std::ios::binary)
          .write(reinterpret_cast<const char*>(fr.image.data),
                 static_cast<std::streamsize>(fr.image.total() * 3));
      std::ofstream(p("x/depth_") + n + ".f32", std::ios::binary)
          .write(reinterpret_cast<const char*>(fr.depth.data),
                 static_cast<std::streamsize>(fr.depth.total() * 4));
    }
  }
  {
    std::ofstream y(p("cal.yaml"));
    y.precision(17);
    y << "K: [" << m.K(0, 0) << ", 0, " << m.K(0, 2) << ", 0, " << m.K(1, 1) << ", " << m.K(1, 2)
      << ", 0, 0, 1]\nT_ee_cam: [";
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) y << (r || c ? ", " : "") << m.T_ee_cam(r, c);
    y << "]\n";
  }
  const ToolRun py = run_command(std::string("/usr/bin/python3 ") + LAPFOV_SOURCE_DIR +
                                     "/tests/ros/write_bag.py " + p("x") + " " + p("py.bag"),
                                 p("py.log"), Capture::kStdoutAndStderr);
  ASSERT_EQ(py.code, 0) << py.output;
  const ToolRun r =
      run_command(import(p("py.bag"), p("py.h5"), "--depth-topic /camera/depth"), p("i.log"));
  ASSERT_EQ(r.code, 0) << r.output;
  const data::SequenceFile f(p("py.h5"));
  ASSERT_EQ(f.meta("bag000").num_frames, m.num_frames);
  double worst = 0;
  for (int i = 0; i < m.num_frames; ++i)
    worst = std::max(worst, (f.poses("bag000")[static_cast<std::size_t>(i)] -
                             s.poses(name)[static_cast<std::size_t>(i)])
                                .cwiseAbs()
                                .maxCoeff());
  EXPECT_LT(worst, 1e-9);  // through quaternions and back
  const double own = warp_error(p("s.h5"), p("wc_s"), p("ws.log"));
  const double imported = warp_error(p("py.h5"), p("wc_py"), p("wp.log"));
  EXPECT_NEAR(imported, own, 1e-6);
  std::cout << "[ros] python3-rosbag bag: warp_check mean error " << imported
            << ", synth_phantom's own file " << own << ", largest pose difference " << worst
            << "\n";
}

// The same images with the arm's joints (UR JointState, names shuffled as a driver may) and its
// flange pose (PoseStamped) instead of tf: both import with the pose at each image's stamp.
TEST_F(Ros, ImportsPosesFromJointStatesAndPoseStamped) {
  const Phantom ph;
  write_calibration(p("cal.yaml"), ph);
  const char* names[6] = {"elbow_joint",   "shoulder_lift_joint", "shoulder_pan_joint",
                          "wrist_1_joint", "wrist_2_joint",       "wrist_3_joint"};
  const int order[6] = {2, 1, 0, 3, 4, 5};  // names[i] is UR5 joint order[i]
  auto q_at = [&](double t) {
    core::Vec6 q = ph.scene.q0;
    q(0) += 0.03 * t;
    q(4) -= 0.02 * t;
    return q;
  };
  cv::Mat rgb(ph.cam.height, ph.cam.width, CV_8UC3, cv::Scalar(90, 60, 40));
  {
    rosbag::Bag b(p("j.bag"), rosbag::bagmode::Write);
    for (int k = 0; k <= 100; ++k) {
      const double t = k / 125.0;
      sensor_msgs::JointState js;
      js.header.stamp = bag_time(t);
      const core::Vec6 q = q_at(t);
      for (int i = 0; i < 6; ++i) {
        js.name.push_back(names[i]);
        js.position.push_back(q(order[i]));
      }
      b.write("/joint_states", bag_time(t), js);
      geometry_msgs::PoseStamped ps;
      ps.header = header(bag_time(t), "base");
      const geometry_msgs::Transform tr = ros1::to_transform(control::ur5_forward(ph.ur5, q));
      ps.pose.position.x = tr.translation.x;
      ps.pose.position.y = tr.translation.y;
      ps.pose.position.z = tr.translation.z;
      ps.pose.orientation = tr.rotation;
      b.write("/tool_pose", bag_time(t), ps);
    }
    for (int i = 0; i < 10; ++i) {
      const double t = 0.01 + i / kRate;
      b.write("/camera/camera_info", bag_time(t), info_msg(ph.cam, bag_time(t)));
      b.write("/camera/image_raw", bag_time(t), image_msg(rgb, bag_time(t)));
    }
  }
  for (const std::string poses : {"joints", "pose"}) {
    const ToolRun r =
        run_command(import(p("j.bag"), p(poses + ".h5"), "--poses " + poses), p(poses + ".log"));
    ASSERT_EQ(r.code, 0) << r.output;
    const data::SequenceFile f(p(poses + ".h5"));
    ASSERT_EQ(f.meta("bag000").num_frames, 10);
    double worst = 0;
    for (int i = 0; i < 10; ++i) {
      const double t = f.timestamps("bag000")[static_cast<std::size_t>(i)] - kBag0;
      const core::Mat4 truth = control::ur5_forward(ph.ur5, q_at(t));
      worst = std::max(
          worst,
          (f.poses("bag000")[static_cast<std::size_t>(i)] - truth).topRightCorner<3, 1>().norm());
    }
    // The joints move linearly, the interpolation is geodesic in SE(3): equal to ~1e-8 m here.
    EXPECT_LT(worst, 1e-6) << poses;
    std::cout << "[ros] --poses " << poses << ": within " << worst << " m of the UR5 model\n";
  }
}

TEST_F(Ros, BadBagsAreOneClearErrorEach) {
  const Phantom ph;
  write_calibration(p("cal.yaml"), ph);
  { rosbag::Bag empty(p("empty.bag"), rosbag::bagmode::Write); }
  ToolRun r = run_command(import(p("empty.bag"), p("o.h5")), p("e.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("empty bag"), std::string::npos) << r.output;

  write_cpp_bag(p("a.bag"), ph, 3);
  r = run_command(import(p("a.bag"), p("o.h5"), "--image-topic /cam/image"), p("m.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("no image topic /cam/image (the bag has: /camera/camera_info"),
            std::string::npos)
      << r.output;
  r = run_command(import(p("a.bag"), p("o.h5"), "--ee-frame flange"), p("f.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("no transform to the flange frame 'flange'"), std::string::npos)
      << r.output;

  cv::Mat rgb(ph.cam.height, ph.cam.width, CV_8UC3, cv::Scalar(90, 60, 40));
  {
    rosbag::Bag b(p("back.bag"), rosbag::bagmode::Write);
    for (int k = 0; k < 40; ++k)
      b.write("/tf", bag_time(k / 125.0), tf_msg(ph.T0, bag_time(k / 125.0)));
    b.write("/camera/camera_info", bag_time(0.1), info_msg(ph.cam, bag_time(0.1)));
    b.write("/camera/image_raw", bag_time(0.1), image_msg(rgb, bag_time(0.2)));
    b.write("/camera/image_raw", bag_time(0.15), image_msg(rgb, bag_time(0.1)));  // goes back
  }
  r = run_command(import(p("back.bag"), p("o.h5")), p("b.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("non-monotonic stamps on /camera/image_raw: message 1"),
            std::string::npos)
      << r.output;
  {
    rosbag::Bag b(p("late.bag"), rosbag::bagmode::Write);
    for (int k = 0; k < 10; ++k)
      b.write("/tf", bag_time(k / 125.0), tf_msg(ph.T0, bag_time(k / 125.0)));
    b.write("/camera/camera_info", bag_time(0.1), info_msg(ph.cam, bag_time(0.1)));
    b.write("/camera/image_raw", bag_time(1.0), image_msg(rgb, bag_time(1.0)));  // after the poses
  }
  r = run_command(import(p("late.bag"), p("o.h5")), p("l.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("from the nearest pose sample"), std::string::npos) << r.output;
  {
    rosbag::Bag b(p("quat.bag"), rosbag::bagmode::Write);
    for (int k = 0; k < 10; ++k) {
      geometry_msgs::PoseStamped ps;  // a default Quaternion is (0, 0, 0, 0)
      ps.header = header(bag_time(k / 125.0), "base");
      ps.pose.orientation.w = k == 4 ? 0.0 : 1.0;
      b.write("/tool_pose", bag_time(k / 125.0), ps);
    }
    b.write("/camera/camera_info", bag_time(0.01), info_msg(ph.cam, bag_time(0.01)));
    b.write("/camera/image_raw", bag_time(0.01), image_msg(rgb, bag_time(0.01)));
  }
  r = run_command(import(p("quat.bag"), p("o.h5"), "--poses pose"), p("q.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("/tool_pose: message 4: a pose whose rotation is no unit quaternion"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(p("o.h5")) &&
               data::SequenceFile(p("o.h5")).meta("bag000").num_frames > 0);
}

// ---- the node against a master ----

class Master {
 public:
  // rosmaster --core on a loopback port of this process's own (20000 + pid % 20000).
  Master() : port_(20000 + static_cast<int>(::getpid() % 20000)) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::execlp("rosmaster", "rosmaster", "--core", "-p", std::to_string(port_).c_str(),
               static_cast<char*>(nullptr));
      ::_exit(127);
    }
    uri_ = "http://127.0.0.1:" + std::to_string(port_);
    ::setenv("ROS_MASTER_URI", uri_.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    ::setenv("ROS_HOME", lapfov::testing::process_temp_dir().c_str(), 1);  // its logs and caches
    for (int i = 0; i < 100 && !listening(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ~Master() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool listening() const {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port_));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return ok;
  }
  const std::string& uri() const { return uri_; }

 private:
  int port_;
  pid_t pid_ = -1;
  std::string uri_;
};

std::vector<std::vector<double>> read_csv(const std::string& path, std::vector<std::string>& cols) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::stringstream h(line);
  for (std::string c; std::getline(h, c, ',');) cols.push_back(c);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::vector<double> row;
    for (std::string c; std::getline(s, c, ',');)
      row.push_back(c.empty() ? NAN : std::atof(c.c_str()));
    rows.push_back(row);
  }
  return rows;
}

// The node's missing inputs, one line each: no master (exit 1, after --wait), no CameraInfo
// (exit 2), no calibration (exit 2).
TEST_F(Ros, TheNodeNamesWhatIsMissing) {
  const Phantom ph;
  write_calibration(p("cal.yaml"), ph);
  const std::string node = bin("lapfov_ros --wait 1 --calibration " + p("cal.yaml"));
  ToolRun r = run_command("ROS_MASTER_URI=http://127.0.0.1:1 " + node, p("m.log"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("no ROS master at http://127.0.0.1:1"), std::string::npos) << r.output;
  const Master master;
  ASSERT_TRUE(master.listening());
  r = run_command(node, p("c.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("no CameraInfo on /camera/camera_info within 1"), std::string::npos)
      << r.output;
  r = run_command(bin("lapfov_ros"), p("k.log"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--calibration (a YAML with T_ee_cam) is required"), std::string::npos)
      << r.output;
}

// lapfov_ros in `mode` (full | perception) fed a 45-frame bag at the camera rate (pausing after
// each image for its tip) through a master of this process's own; its tips against deploy's on
// the same frames, its commands against the limits (full) or none at all (perception).
class RosNode : public Ros {
 protected:
  void check(const std::string& mode);
};

void RosNode::check(const std::string& mode) {
  const bool full = mode == "full";
  const Phantom ph;
  write_calibration(p("cal.yaml"), ph);
  const int n = 45;  // 3 s at 15 Hz
  write_cpp_bag(p("a.bag"), ph, n);
  // deploy's pipeline on the same frames: the bag imported, every frame processed.
  ASSERT_EQ(run_command(import(p("a.bag"), p("a.h5")), p("i.log")).code, 0);
  // One YAML for both, as a lab runs them. --tip-gate 0 (the largest component every frame) makes
  // a frame's tip a function of that frame alone, whatever the tracker saw before it.
  {
    std::ofstream y(p("deploy.yaml"));
    y << "seg-model: " << LAPFOV_SOURCE_DIR
      << "/weights/seg_phantom.pt\ndepth-model: " << LAPFOV_SOURCE_DIR
      << "/weights/robodepth_phantom.pt\ntip-gate: 0\nquiet: true\n";
  }
  const ToolRun d =
      run_command(bin("deploy --config " + p("deploy.yaml") + " --source hdf5 --input " +
                      p("a.h5") + " --clock simulated --duration 3 --out " + p("deploy")),
                  p("d.log"));
  ASSERT_EQ(d.code, 0) << d.output;
  const nlohmann::json rep = nlohmann::json::parse(std::ifstream(p("deploy/report.json")));
  std::vector<std::string> cols;
  const auto log_rows = read_csv(p("deploy/perception_log.csv"), cols);
  const auto col = [&](const std::string& c) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), c) - cols.begin());
  };
  const std::size_t cu = col("tip_u_px"), cv_ = col("tip_v_px"), cf = col("tip_found"),
                    ci = col("source_frame");
  ASSERT_LT(ci, cols.size());
  // deploy's rows by frame index: on the simulated clock a row for every frame.
  std::map<int, std::vector<double>> rows;
  for (const auto& r : log_rows) rows[static_cast<int>(r[ci])] = r;
  ASSERT_EQ(static_cast<int>(rows.size()), n) << rep.dump(1);

  const Master master;
  ASSERT_TRUE(master.listening()) << "rosmaster did not start on " << master.uri();
  const pid_t node = ::fork();
  if (node == 0) {
    const std::string log = p("node.log");
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const std::string cmd =
        bin("lapfov_ros --config " + p("deploy.yaml") + " --calibration " + p("cal.yaml") +
            " --out " + p("node") + " --camera-rate 15 --duration 60 --mode " + mode);
    ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int argc = 1;
  char arg0[] = "test_ros";
  char* argv[] = {arg0, nullptr};
  ros::init(argc, argv, "lapfov_ros_test",
            ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  std::mutex mu;
  std::vector<geometry_msgs::PointStamped> tips;
  std::vector<geometry_msgs::TwistStamped> cmds;
  double diag_frames = 0;
  ros::Subscriber diag_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(mu);
        for (const auto& st : m->status)
          for (const auto& kv : st.values)
            if (kv.key == "frames_processed") diag_frames = std::atof(kv.value.c_str());
      });
  ros::Subscriber tip_sub = nh.subscribe<geometry_msgs::PointStamped>(
      "/lapfov_ros/tip_pixel", 100, [&](const geometry_msgs::PointStamped::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(mu);
        tips.push_back(*m);
      });
  ros::Subscriber cmd_sub = nh.subscribe<geometry_msgs::TwistStamped>(
      "/lapfov_ros/cmd_twist", 2000, [&](const geometry_msgs::TwistStamped::ConstPtr& m) {
        const std::lock_guard<std::mutex> lock(mu);
        cmds.push_back(*m);
      });
  ros::Publisher img_pub = nh.advertise<sensor_msgs::Image>("/camera/image_raw", 4),
                 info_pub = nh.advertise<sensor_msgs::CameraInfo>("/camera/camera_info", 4, true),
                 tf_pub = nh.advertise<tf2_msgs::TFMessage>("/tf", 100);
  // The node waits for CameraInfo and a pose, then subscribes the images.
  info_pub.publish(info_msg(ph.cam, ros::Time::now()));
  for (int i = 0; i < 600 && img_pub.getNumSubscribers() == 0; ++i) {
    tf_pub.publish(tf_msg(ph.T0, ros::Time::now()));
    info_pub.publish(info_msg(ph.cam, ros::Time::now()));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GT(img_pub.getNumSubscribers(), 0u) << "the node did not subscribe the images";
  for (int i = 0; i < 10; ++i) {  // the driver keeps publishing the pose
    tf_pub.publish(tf_msg(ph.T0, ros::Time::now()));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Play the bag at its own rate, stamps moved onto the ROS clock. After each image the playback
  // pauses until the node has published that frame's tip (at most 2 s), the arm held where it
  // is by a fresh /tf every 8 ms; the pauses move the later stamps on with the clock. However
  // loaded the machine, the node sees every frame.
  ros::Time now0;
  ros::Duration paused(0.0);
  auto shifted = [&](const ros::Time& t) { return now0 + paused + (t - bag_time(0)); };
  std::map<std::uint64_t, int> frame_of_stamp;  // a published image's stamp [ns] -> its frame
  {
    rosbag::Bag bag(p("a.bag"));
    rosbag::View view(bag);
    const ros::Time play0 = ros::Time::now() + ros::Duration(0.02);
    // The bag's stamps moved onto the ROS clock of its playback.
    now0 = play0 - (view.getBeginTime() - bag_time(0));
    // The pose held while playback waits: the start pose until the bag's first /tf (a first
    // image waited on before any /tf of the bag would otherwise leave the node without a fresh
    // pose while it starts on a loaded machine: "no state from the robot").
    tf2_msgs::TFMessage last_tf = tf_msg(ph.T0, ros::Time::now());
    for (const rosbag::MessageInstance& m : view) {
      ros::Time::sleepUntil(play0 + paused + (m.getTime() - view.getBeginTime()));
      if (const auto im = m.instantiate<sensor_msgs::Image>()) {
        if (m.getTopic() != "/camera/image_raw") continue;
        sensor_msgs::Image c = *im;
        c.header.stamp = shifted(im->header.stamp);
        frame_of_stamp[c.header.stamp.toNSec()] =
            static_cast<int>(std::lround((im->header.stamp - bag_time(0)).toSec() * kRate));
        std::size_t before = 0;
        {
          const std::lock_guard<std::mutex> lock(mu);
          before = tips.size();
        }
        img_pub.publish(c);
        const ros::Time wait0 = ros::Time::now();
        for (bool answered = false; !answered && (ros::Time::now() - wait0).toSec() < 2.0;) {
          std::this_thread::sleep_for(std::chrono::milliseconds(8));
          tf2_msgs::TFMessage hold = last_tf;
          for (auto& t : hold.transforms) t.header.stamp = ros::Time::now();
          if (!hold.transforms.empty()) tf_pub.publish(hold);
          const std::lock_guard<std::mutex> lock(mu);
          answered = tips.size() > before;
        }
        paused += ros::Time::now() - wait0;
      } else if (const auto tf = m.instantiate<tf2_msgs::TFMessage>()) {
        tf2_msgs::TFMessage c = *tf;
        for (auto& t : c.transforms) t.header.stamp = shifted(t.header.stamp);
        tf_pub.publish(c);
        last_tf = c;
      } else if (const auto info = m.instantiate<sensor_msgs::CameraInfo>()) {
        sensor_msgs::CameraInfo c = *info;
        c.header.stamp = shifted(info->header.stamp);
        info_pub.publish(c);
      }
    }
  }
  int status = 0;
  if (full) {
    // The pose stops (the driver is gone): the node, commanding from the newest pose, must not
    // go on with a stale one; 25 ticks without a fresh pose end its run (exit 1, one line).
    bool exited = false;
    for (int i = 0; i < 500 && !exited; ++i) {
      exited = ::waitpid(node, &status, WNOHANG) == node;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!exited) {
      ::kill(node, SIGKILL);
      ::waitpid(node, &status, 0);
    }
    EXPECT_TRUE(exited) << "the node went on without a pose";
  } else {
    ::kill(node, SIGTERM);
    ::waitpid(node, &status, 0);
  }
  spinner.stop();
  std::ifstream nl(p("node.log"));
  const std::string node_log((std::istreambuf_iterator<char>(nl)), {});
  ASSERT_TRUE(WIFEXITED(status)) << node_log;
  if (full) {
    EXPECT_EQ(WEXITSTATUS(status), 1) << node_log;
    EXPECT_NE(node_log.find("robot link lost"), std::string::npos) << node_log;
  } else {
    EXPECT_EQ(WEXITSTATUS(status), 0) << node_log;
  }

  const std::lock_guard<std::mutex> lock(mu);
  const nlohmann::json node_rep = nlohmann::json::parse(std::ifstream(p("node/report.json")));
  EXPECT_EQ(node_rep["safety"]["fault"], "none") << node_rep.dump(1);
  // A tip for every frame deploy found one in (the node saw every frame), each stamped with its
  // image's own stamp.
  long deploy_tips = 0;
  for (const auto& kv : rows) deploy_tips += kv.second[cf] == 1.0;
  ASSERT_GE(deploy_tips, 10);
  ASSERT_EQ(static_cast<long>(tips.size()), deploy_tips) << node_log;
  double worst = 0;
  int compared = 0;
  for (const geometry_msgs::PointStamped& t : tips) {
    const auto it = frame_of_stamp.find(t.header.stamp.toNSec());
    ASSERT_NE(it, frame_of_stamp.end()) << "a tip stamped " << t.header.stamp << ": no such image";
    const int i = it->second;
    ASSERT_GE(i, 0);
    ASSERT_LT(i, n);
    ASSERT_TRUE(rows.count(i)) << "frame " << i;
    const auto& row = rows.at(i);
    ++compared;
    ASSERT_EQ(row[cf], 1.0) << "frame " << i << ": the node found a tip, deploy did not";
    worst = std::max({worst, std::abs(t.point.x - row[cu]), std::abs(t.point.y - row[cv_])});
    if (std::getenv("LAPFOV_TEST_VERBOSE"))
      std::cout << "frame " << i << " node " << t.point.x << "," << t.point.y << " deploy "
                << row[cu] << "," << row[cv_] << "\n";
  }
  EXPECT_EQ(compared, deploy_tips);
  EXPECT_LE(worst, 0.5);
  const control::SafetyLimits limits;
  double vmax = 0, wmax = 0;
  for (const geometry_msgs::TwistStamped& c : cmds) {
    const Eigen::Vector3d v(c.twist.linear.x, c.twist.linear.y, c.twist.linear.z),
        w(c.twist.angular.x, c.twist.angular.y, c.twist.angular.z);
    ASSERT_TRUE(v.allFinite() && w.allFinite());
    vmax = std::max(vmax, v.norm());
    wmax = std::max(wmax, w.norm());
  }
  EXPECT_GT(diag_frames, 10.0);  // /diagnostics counted the frames
  if (!full) {
    EXPECT_TRUE(cmds.empty()) << cmds.size() << " commands from a perception-only node";
    std::cout << "[ros] perception-only node: " << tips.size() << " tips for " << n << " frames, "
              << compared << " compared, largest difference to deploy's " << worst
              << " px, no command\n";
    return;
  }
  EXPECT_GT(cmds.size(), 100u);
  EXPECT_GT(vmax, 0.0);                                  // the controller acted
  const geometry_msgs::Twist& last = cmds.back().twist;  // the stop: a zero twist
  EXPECT_EQ(std::abs(last.linear.x) + std::abs(last.linear.y) + std::abs(last.linear.z) +
                std::abs(last.angular.x) + std::abs(last.angular.y) + std::abs(last.angular.z),
            0.0);
  EXPECT_LE(vmax, limits.max_linear_speed_mps + 1e-9);
  EXPECT_LE(wmax, limits.max_angular_speed_radps + 1e-9);
  std::cout << "[ros] node: " << tips.size() << " tips published for " << n << " frames, "
            << compared << " compared, largest difference to deploy's " << worst << " px; "
            << cmds.size() << " commands, max " << vmax << " m/s, " << wmax << " rad/s\n";
}

TEST_F(RosNode, FedABagAtTheCameraRateItPublishesDeploysTipsAndLimitedCommands) {
  check("full");
}

TEST_F(RosNode, PerceptionOnlyItPublishesTheSameTipsAndNoCommand) {
  check("perception");
}

}  // namespace
}  // namespace lapfov::testing
