#pragma once
// A ROS 1 bag -> one lapfov.sequence/1 sequence (SPEC §3, import_rosbag): the images of one topic
// (sensor_msgs/Image or CompressedImage), each given the flange pose interpolated at its header
// stamp (runtime::interpolate_pose, the recorder's) from the bag's poses (tf base -> ee,
// geometry_msgs/PoseStamped, or sensor_msgs/JointState through the UR5 model), K and the
// distortion from the CameraInfo topic, T_ee_cam from the calibration YAML; optionally a depth
// image topic (32FC1 [m] / 16UC1 [mm], the same stamps) as the sequence's depth.
#include <string>
#include <vector>

#include "lapfov/control/ur5.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::ros1 {

enum class BagPoses { kTf, kPoseStamped, kJointState };
BagPoses parse_bag_poses(const std::string& s);  ///< "tf" | "pose" | "joints"
const char* to_string(BagPoses p) noexcept;

struct BagImportOptions {
  std::string bag, out, sequence = "bag000";
  std::string image_topic = "/camera/image_raw";
  std::string camera_info_topic;  ///< empty: the image topic's folder + "/camera_info"
  std::string depth_topic;        ///< empty: no depth
  BagPoses poses = BagPoses::kTf;
  std::string base_frame = "base", ee_frame = "tool0";  ///< tf: the flange pose base -> ee
  std::string pose_topic = "/tool_pose";                ///< PoseStamped of the flange in base
  std::string joint_topic = "/joint_states";            ///< JointState, UR5 joints
  control::Ur5Model ur5;
  core::Mat4 T_ee_cam = core::Mat4::Identity();
  /// An image farther than this from its nearest pose sample is refused [s].
  double max_pose_gap_s = 0.05;
};

struct BagImportSummary {
  int frames = 0;
  long pose_samples = 0;
  double max_pose_gap_s = 0;  ///< largest distance of an image stamp to its nearest pose sample
  double first_stamp_s = 0, last_stamp_s = 0;
  int width = 0, height = 0;
  std::string image_type;  ///< sensor_msgs/Image | sensor_msgs/CompressedImage
};

/// The camera-info topic of an image topic: "/cam/image_raw" -> "/cam/camera_info".
std::string camera_info_topic_of(const std::string& image_topic);

/// Imports the bag. Throws data::DataError (one line, naming the bag and topic) on a bag that
/// cannot be read, is empty or lacks a topic (the topics it has are listed), images or poses whose
/// stamps do not increase, images outside the poses' time span (max_pose_gap_s), an image of
/// another size than its CameraInfo, a depth image missing for an image's stamp.
BagImportSummary import_bag(const BagImportOptions& o);

}  // namespace lapfov::ros1
