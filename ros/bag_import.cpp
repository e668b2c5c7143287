#include "bag_import.hpp"

#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <sstream>

#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/JointState.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/sequence_recorder.hpp"
#include "lapfov/runtime/recorder.hpp"
#include "ros_convert.hpp"

namespace lapfov::ros1 {

namespace {

constexpr const char* kPoseNames[] = {"tf", "pose", "joints"};  // BagPoses order

// UR joint names in the UR5 model's order (ur_robot_driver's joint_states).
const char* const kUrJoints[6] = {"shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                  "wrist_1_joint",      "wrist_2_joint",       "wrist_3_joint"};

struct PoseHistory {
  std::vector<double> t;
  std::vector<core::Mat4> T;
};

class BagError {
 public:
  explicit BagError(std::string bag) : bag_(std::move(bag)) {}
  [[noreturn]] void fail(const std::string& msg) const { throw data::DataError(bag_ + ": " + msg); }

 private:
  std::string bag_;
};

// Each stamp of `topic` must come after the one before (bag order).
struct Monotonic {
  std::string topic;
  double last = -INFINITY;
  long count = 0;
  void check(double t, const BagError& err) {
    if (!(t > last)) {
      std::ostringstream s;
      s.precision(17);
      s << "non-monotonic stamps on " << topic << ": message " << count << " is stamped " << t
        << " s, not after the previous " << last << " s";
      err.fail(s.str());
    }
    last = t;
    ++count;
  }
};

std::map<std::string, std::string> topics_of(const rosbag::Bag& bag, std::size_t* messages) {
  rosbag::View all(bag);
  *messages = all.size();
  std::map<std::string, std::string> out;
  for (const rosbag::ConnectionInfo* c : all.getConnections()) out[c->topic] = c->datatype;
  return out;
}

std::string list(const std::map<std::string, std::string>& topics) {
  std::string s;
  for (const auto& [topic, type] : topics) s += (s.empty() ? "" : ", ") + topic + " (" + type + ")";
  return s;
}

void need_topic(const std::map<std::string, std::string>& topics, const std::string& topic,
                const std::vector<std::string>& types, const std::string& what,
                const BagError& err) {
  const auto it = topics.find(topic);
  if (it == topics.end())
    err.fail("no " + what + " topic " + topic + " (the bag has: " + list(topics) + ")");
  for (const std::string& t : types)
    if (it->second == t) return;
  err.fail(what + " topic " + topic + " is " + it->second + ", not " + types.front());
}

PoseHistory read_tf(const rosbag::Bag& bag, const BagImportOptions& o, const BagError& err) {
  // Every transform into tf2's buffer; a sample at each stamp of a transform that moves the ee
  // frame's chain (the transform whose child is ee_frame, or any dynamic link on the way).
  tf2::BufferCore buffer(ros::Duration(std::numeric_limits<int>::max() / 2));
  std::vector<double> stamps;
  Monotonic mono{"/tf (" + o.ee_frame + ")"};
  rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static"}));
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<tf2_msgs::TFMessage>();
    if (!msg) continue;
    const bool is_static = m.getTopic() == "/tf_static";
    for (const geometry_msgs::TransformStamped& t : msg->transforms) {
      buffer.setTransform(t, "bag", is_static);
      if (!is_static && t.child_frame_id == o.ee_frame) {
        mono.check(t.header.stamp.toSec(), err);
        stamps.push_back(t.header.stamp.toSec());
      }
    }
  }
  if (stamps.empty()) err.fail("no transform to the flange frame '" + o.ee_frame + "' on /tf");
  PoseHistory h;
  for (const double s : stamps) {
    try {
      const geometry_msgs::TransformStamped t =
          buffer.lookupTransform(o.base_frame, o.ee_frame, ros::Time(s));
      h.t.push_back(s);
      h.T.push_back(to_mat4(t.transform));
    } catch (const tf2::TransformException& e) {
      err.fail("tf " + o.base_frame + " -> " + o.ee_frame + " at " + std::to_string(s) +
               " s: " + e.what());
    }
  }
  return h;
}

// The poses of the messages of type M on `topic`, in bag order: each stamp must come after the
// one before, and pose_of(message, index) gives its T_base_ee.
template <class M, class PoseOf>
PoseHistory read_stamped(const rosbag::Bag& bag, const std::string& topic, const BagError& err,
                         PoseOf pose_of) {
  PoseHistory h;
  Monotonic mono{topic};
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<M>();
    if (!msg) continue;
    mono.check(msg->header.stamp.toSec(), err);
    h.T.push_back(pose_of(*msg, h.t.size()));
    h.t.push_back(msg->header.stamp.toSec());
  }
  return h;
}

PoseHistory read_pose_topic(const rosbag::Bag& bag, const BagImportOptions& o,
                            const BagError& err) {
  return read_stamped<geometry_msgs::PoseStamped>(
      bag, o.pose_topic, err, [&](const geometry_msgs::PoseStamped& p, std::size_t index) {
        if (!p.header.frame_id.empty() && !o.base_frame.empty() &&
            p.header.frame_id != o.base_frame)
          err.fail(o.pose_topic + " is in frame '" + p.header.frame_id + "', not the base frame '" +
                   o.base_frame + "' (--base-frame)");
        try {
          return to_mat4(p.pose);
        } catch (const data::DataError& e) {
          err.fail(o.pose_topic + ": message " + std::to_string(index) + ": " + e.what());
        }
      });
}

PoseHistory read_joints(const rosbag::Bag& bag, const BagImportOptions& o, const BagError& err) {
  return read_stamped<sensor_msgs::JointState>(
      bag, o.joint_topic, err, [&](const sensor_msgs::JointState& js, std::size_t) {
        core::Vec6 q;
        for (int j = 0; j < 6; ++j) {
          std::size_t k = static_cast<std::size_t>(j);
          if (!js.name.empty()) {  // by name: a driver may publish them in any order
            k = js.name.size();
            for (std::size_t i = 0; i < js.name.size(); ++i)
              if (js.name[i] == kUrJoints[j]) k = i;
            if (k == js.name.size())
              err.fail(o.joint_topic + " has no joint '" + kUrJoints[j] + "' (UR joint names)");
          }
          if (k >= js.position.size())
            err.fail(o.joint_topic + ": a JointState with " + std::to_string(js.position.size()) +
                     " positions, the UR5 has 6");
          q(j) = js.position[k];
        }
        return control::ur5_forward(o.ur5, q);
      });
}

}  // namespace

BagPoses parse_bag_poses(const std::string& s) {
  return core::enum_parse<BagPoses>(s, kPoseNames, "--poses");
}
const char* to_string(BagPoses p) noexcept {
  return core::enum_name(p, kPoseNames);
}

std::string camera_info_topic_of(const std::string& image_topic) {
  const std::size_t slash = image_topic.rfind('/');
  return (slash == std::string::npos ? std::string() : image_topic.substr(0, slash)) +
         "/camera_info";
}

BagImportSummary import_bag(const BagImportOptions& o) {
  const BagError err(o.bag);
  rosbag::Bag bag;
  try {
    bag.open(o.bag, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    err.fail(std::string("cannot read the bag: ") + e.what());
  }
  std::size_t messages = 0;
  const std::map<std::string, std::string> topics = topics_of(bag, &messages);
  if (messages == 0) err.fail("empty bag (no messages)");
  const std::string info_topic =
      o.camera_info_topic.empty() ? camera_info_topic_of(o.image_topic) : o.camera_info_topic;
  need_topic(topics, o.image_topic, {"sensor_msgs/Image", "sensor_msgs/CompressedImage"}, "image",
             err);
  need_topic(topics, info_topic, {"sensor_msgs/CameraInfo"}, "camera info", err);
  if (!o.depth_topic.empty())
    need_topic(topics, o.depth_topic, {"sensor_msgs/Image"}, "depth", err);
  PoseHistory poses;
  if (o.poses == BagPoses::kTf) {
    need_topic(topics, "/tf", {"tf2_msgs/TFMessage"}, "tf", err);
    poses = read_tf(bag, o, err);
  } else if (o.poses == BagPoses::kPoseStamped) {
    need_topic(topics, o.pose_topic, {"geometry_msgs/PoseStamped"}, "pose", err);
    poses = read_pose_topic(bag, o, err);
  } else {
    need_topic(topics, o.joint_topic, {"sensor_msgs/JointState"}, "joint state", err);
    poses = read_joints(bag, o, err);
  }
  if (poses.t.empty()) err.fail("no pose samples");

  BagImportSummary sum;
  sum.pose_samples = static_cast<long>(poses.t.size());
  sum.image_type = topics.at(o.image_topic);
  std::vector<double> dist;
  core::PinholeCamera cam;
  {
    rosbag::View info(bag, rosbag::TopicQuery(info_topic));
    sensor_msgs::CameraInfo::ConstPtr first;
    for (const rosbag::MessageInstance& m : info)
      if ((first = m.instantiate<sensor_msgs::CameraInfo>())) break;
    if (!first) err.fail("no CameraInfo message on " + info_topic);
    cam = camera_from_info(*first, o.bag + ": " + info_topic, &dist);
  }
  sum.width = cam.width;
  sum.height = cam.height;
  data::SequenceMeta meta = data::camera_sequence_meta(o.sequence, 0, cam, o.T_ee_cam);
  meta.dist = dist;
  meta.has_depth = !o.depth_topic.empty();
  data::SequenceRecorder out(o.out, meta);

  std::deque<data::Frame> images;    // waiting for their depth image
  std::map<double, cv::Mat> depths;  // depth images by stamp, not yet matched
  Monotonic mono_img{o.image_topic}, mono_depth{o.depth_topic};
  const std::string what = o.bag + ": " + o.image_topic;
  auto write_ready = [&](bool at_end) {
    while (!images.empty()) {
      data::Frame& f = images.front();
      if (meta.has_depth) {
        const auto d = depths.find(f.timestamp_s);
        if (d == depths.end()) {
          if (!at_end && images.size() < 64 &&
              (depths.empty() || depths.rbegin()->first < f.timestamp_s))
            return;  // its depth may still come
          std::ostringstream s;
          s.precision(17);
          s << "no depth image on " << o.depth_topic << " stamped " << f.timestamp_s
            << " s (the stamp of an image on " << o.image_topic << ")";
          err.fail(s.str());
        }
        f.depth = d->second;
        depths.erase(depths.begin(), std::next(d));
      }
      double gap = 0;
      f.T_base_ee = runtime::interpolate_pose(poses.t.data(), poses.T.data(), poses.t.size(),
                                              f.timestamp_s, &gap);
      if (gap > o.max_pose_gap_s) {
        std::ostringstream s;
        s.precision(17);
        s << "the image stamped " << f.timestamp_s << " s on " << o.image_topic << " is " << gap
          << " s from the nearest pose sample (poses span " << poses.t.front() << " .. "
          << poses.t.back() << " s; --max-pose-gap " << o.max_pose_gap_s << ")";
        err.fail(s.str());
      }
      sum.max_pose_gap_s = std::max(sum.max_pose_gap_s, gap);
      out.append(f);
      if (sum.frames == 0) sum.first_stamp_s = f.timestamp_s;
      sum.last_stamp_s = f.timestamp_s;
      ++sum.frames;
      images.pop_front();
    }
  };
  std::vector<std::string> frame_topics{o.image_topic};
  if (meta.has_depth) frame_topics.push_back(o.depth_topic);
  rosbag::View view(bag, rosbag::TopicQuery(frame_topics));
  for (const rosbag::MessageInstance& m : view) {
    if (m.getTopic() == o.image_topic) {
      data::Frame f;
      double stamp = 0;
      if (const auto im = m.instantiate<sensor_msgs::Image>()) {
        stamp = im->header.stamp.toSec();
        f.image = image_to_rgb(*im, what);
      } else if (const auto ci = m.instantiate<sensor_msgs::CompressedImage>()) {
        stamp = ci->header.stamp.toSec();
        f.image = compressed_to_rgb(*ci, what);
      } else {
        continue;
      }
      mono_img.check(stamp, err);
      if (f.image.cols != cam.width || f.image.rows != cam.height)
        err.fail(o.image_topic + ": a " + std::to_string(f.image.cols) + "x" +
                 std::to_string(f.image.rows) + " image, its CameraInfo (" + info_topic +
                 ") says " + std::to_string(cam.width) + "x" + std::to_string(cam.height));
      f.timestamp_s = stamp;
      images.push_back(std::move(f));
    } else if (const auto d = m.instantiate<sensor_msgs::Image>()) {
      mono_depth.check(d->header.stamp.toSec(), err);
      cv::Mat dm = depth_to_m(*d, o.bag + ": " + o.depth_topic);
      if (dm.cols != cam.width || dm.rows != cam.height)
        err.fail(o.depth_topic + ": a depth image of another size than the camera's");
      depths[d->header.stamp.toSec()] = dm;
    }
    write_ready(false);
  }
  write_ready(true);
  if (sum.frames == 0) err.fail("no images on " + o.image_topic);
  out.close();
  return sum;
}

}  // namespace lapfov::ros1
