#include "ros_convert.hpp"

#include <cmath>

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/data/errors.hpp"

namespace lapfov::ros1 {

cv::Mat image_to_rgb(const sensor_msgs::Image& msg, const std::string& what) {
  try {
    return cv_bridge::toCvCopy(msg, sensor_msgs::image_encodings::RGB8)->image;
  } catch (const std::exception& e) {
    throw data::DataError(what + ": an image with encoding '" + msg.encoding + "' (" +
                          std::to_string(msg.width) + "x" + std::to_string(msg.height) +
                          ") cannot be read as RGB: " + e.what());
  }
}

cv::Mat depth_to_m(const sensor_msgs::Image& msg, const std::string& what) {
  namespace enc = sensor_msgs::image_encodings;
  if (msg.encoding != enc::TYPE_32FC1 && msg.encoding != enc::TYPE_16UC1)
    throw data::DataError(what + ": a depth image must be 32FC1 [m] or 16UC1 [mm], not '" +
                          msg.encoding + "'");
  cv::Mat d;
  try {
    d = cv_bridge::toCvCopy(msg)->image;
  } catch (const std::exception& e) {
    throw data::DataError(what + ": a malformed depth image: " + e.what());
  }
  if (d.type() == CV_32FC1) return d;
  cv::Mat m;
  d.convertTo(m, CV_32FC1, 1e-3);
  return m;
}

cv::Mat compressed_to_rgb(const sensor_msgs::CompressedImage& msg, const std::string& what) {
  const cv::Mat bgr = cv::imdecode(msg.data, cv::IMREAD_COLOR);
  if (bgr.empty())
    throw data::DataError(what + ": a compressed image (format '" + msg.format +
                          "') that does not decode");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

core::Mat4 to_mat4(const geometry_msgs::Transform& t) {
  const Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  const core::Vec3 p(t.translation.x, t.translation.y, t.translation.z);
  if (!q.coeffs().allFinite() || !p.allFinite())
    throw data::DataError("a pose with a non-finite component");
  if (std::abs(q.squaredNorm() - 1.0) > 0.01)
    throw data::DataError(
        "a pose whose rotation is no unit quaternion (x y z w = " + std::to_string(q.x()) + " " +
        std::to_string(q.y()) + " " + std::to_string(q.z()) + " " + std::to_string(q.w()) + ")");
  core::Mat4 T = core::Mat4::Identity();
  T.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  T.topRightCorner<3, 1>() = p;
  return T;
}

core::Mat4 to_mat4(const geometry_msgs::Pose& p) {
  geometry_msgs::Transform t;
  t.translation.x = p.position.x;
  t.translation.y = p.position.y;
  t.translation.z = p.position.z;
  t.rotation = p.orientation;
  return to_mat4(t);
}

geometry_msgs::Transform to_transform(const core::Mat4& T) {
  const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
  geometry_msgs::Transform t;
  t.translation.x = T(0, 3);
  t.translation.y = T(1, 3);
  t.translation.z = T(2, 3);
  t.rotation.w = q.w();
  t.rotation.x = q.x();
  t.rotation.y = q.y();
  t.rotation.z = q.z();
  return t;
}

core::PinholeCamera camera_from_info(const sensor_msgs::CameraInfo& info, const std::string& what,
                                     std::vector<double>* dist) {
  if (info.width == 0 || info.height == 0)
    throw data::DataError(what + ": CameraInfo with an image size of 0 (uncalibrated camera?)");
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K(r, c) = info.K[static_cast<std::size_t>(3 * r + c)];
  if (!(K(0, 0) > 0 && K(1, 1) > 0) || K(2, 2) != 1.0 || K(1, 0) != 0 || K(2, 0) != 0 ||
      K(2, 1) != 0 || !K.allFinite())
    throw data::DataError(what +
                          ": CameraInfo K is no pinhole matrix (fx, fy > 0, last row "
                          "0 0 1)");
  if (dist) {
    dist->assign(info.D.begin(), info.D.end());
    bool any = false;
    for (double d : *dist) any = any || d != 0.0;
    if (!any) dist->clear();
  }
  return core::PinholeCamera::from_K(K, static_cast<int>(info.width),
                                     static_cast<int>(info.height));
}

}  // namespace lapfov::ros1
