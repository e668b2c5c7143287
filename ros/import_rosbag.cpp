// import_rosbag: a ROS 1 bag (an image topic with its CameraInfo, flange poses as tf, PoseStamped
// or UR JointState) -> one lapfov.sequence/1 sequence, each image with the pose interpolated at
// its stamp; T_ee_cam from the calibration YAML (docs/ros.md, docs/formats.md).
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "bag_import.hpp"
#include "lapfov/app/cli.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/data/pose_import.hpp"

namespace {

constexpr char kAbout[] =
    R"(import_rosbag: a ROS 1 bag -> lapfov.sequence/1 (docs/ros.md). Each image of --image-topic
gets the flange pose interpolated at its header stamp from --poses (tf base -> ee, a PoseStamped
topic, or UR JointState through the UR5 model), K and dist from its CameraInfo, T_ee_cam from
--calibration; --depth-topic adds a depth image per frame (same stamps).)";

struct Options {
  lapfov::ros1::BagImportOptions b;
  std::string poses = "tf", calibration;
  bool quiet = false;
};

void add_options(CLI::App& app, Options& o) {
  lapfov::ros1::BagImportOptions& b = o.b;
  app.add_option("--bag", b.bag, "ROS 1 bag to read")->required();
  app.add_option("--out", b.out, "sequence file (HDF5) to write")->required();
  app.add_option("--calibration", o.calibration,
                 "calibration YAML with T_ee_cam (calibrate_hand_eye; docs/formats.md)")
      ->required();
  lapfov::app::add_option_rows(
      app,
      {{"--sequence", &b.sequence, "sequence name in the file"},
       {"--image-topic", &b.image_topic, "sensor_msgs/Image or sensor_msgs/CompressedImage topic"},
       {"--camera-info-topic", &b.camera_info_topic,
        "sensor_msgs/CameraInfo topic (default: the image topic's folder + /camera_info)"},
       {"--depth-topic", &b.depth_topic,
        "optional depth image topic (32FC1 [m] or 16UC1 [mm], the images' stamps)"},
       {"--poses", &o.poses,
        "flange poses: tf (--base-frame -> --ee-frame on /tf, /tf_static) | pose (--pose-topic, "
        "PoseStamped in the base frame) | joints (--joint-topic, UR5)"},
       {"--base-frame", &b.base_frame, "robot base frame"},
       {"--ee-frame", &b.ee_frame, "flange (tool0) frame"},
       {"--pose-topic", &b.pose_topic, "geometry_msgs/PoseStamped topic (--poses pose)"},
       {"--joint-topic", &b.joint_topic, "sensor_msgs/JointState topic (--poses joints)"},
       {"--max-pose-gap", &b.max_pose_gap_s,
        "refuse an image farther than this from its nearest pose sample [s]"},
       {"--quiet", &o.quiet, "no summary line"}});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--bag", "--calibration"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

int run(const Options& o) {
  lapfov::ros1::BagImportOptions b = o.b;
  b.poses = lapfov::ros1::parse_bag_poses(o.poses);
  if (!(b.max_pose_gap_s > 0)) throw std::invalid_argument("--max-pose-gap must be > 0");
  b.T_ee_cam = lapfov::data::read_calibration_yaml(o.calibration).T_ee_cam;
  const lapfov::ros1::BagImportSummary s = lapfov::ros1::import_bag(b);
  if (!o.quiet)
    std::cout << "import_rosbag: " << s.frames << " frames (" << s.width << "x" << s.height << ", "
              << s.image_type << ") over " << s.last_stamp_s - s.first_stamp_s << " s, "
              << s.pose_samples << " pose samples (" << lapfov::ros1::to_string(b.poses)
              << "), largest image-to-pose gap " << s.max_pose_gap_s * 1e3 << " ms -> " << b.out
              << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"import_rosbag", kAbout}, add_options, run);
}
