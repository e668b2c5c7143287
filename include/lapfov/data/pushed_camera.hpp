#pragma once
// A live camera whose frames are pushed in by the caller (a middleware subscriber's callback, e.g.
// the ROS node's image callback) instead of read from a device: the same latest-frame policy,
// stamps and statistics as data::open_camera, so runtime::Deployment runs it exactly like
// `deploy --source camera`.
//
//   auto cam = std::make_unique<lapfov::data::PushedCamera>(cv::Size(640, 480), 30.0, "ros /img");
//   // callback thread:  cam->push(frame);   (frame.stamp_s on data::monotonic_s()'s clock)
//   // at shutdown:      cam->close("node shutting down");
#include <condition_variable>
#include <mutex>
#include <string>

#include "lapfov/data/frame_source.hpp"

namespace lapfov::data {

class PushedCamera final : public LiveCamera {
 public:
  /// Frames must be `size` (CV_8UC3 RGB); `rate_hz` > 0 is the nominal rate the caller expects;
  /// grab() waits up to `frame_timeout_s` for a frame. Throws DataError on a bad size or rate.
  PushedCamera(cv::Size size, double rate_hz, std::string description,
               double frame_timeout_s = 1.0);
  /// Hands over the next frame (copied): `rgb` of the camera's size, `stamp_s` its capture time
  /// on the host monotonic clock (data::monotonic_s(); NaN: now), and optionally the flange pose
  /// it was taken at (has_pose) and ground truth. A frame not grabbed before the next push
  /// counts as dropped. Throws DataError on a frame of another size or type (nothing is kept).
  void push(const SourceFrame& frame);
  /// The stream has ended (`reason`): a waiting and every later grab() returns false with the
  /// camera disconnected, which ends a Deployment run ("camera stream ended").
  void close(const std::string& reason);

  bool grab(const FrameRequest& req, SourceFrame& out) override;
  double nominal_rate_hz() const override { return rate_; }
  long frame_count() const override { return -1; }
  cv::Size frame_size() const override { return size_; }
  bool recorded() const override { return false; }
  std::string describe() const override { return description_; }
  CameraStats stats() const override;

 private:
  cv::Size size_;
  double rate_, timeout_s_;
  std::string description_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  SourceFrame latest_;
  bool fresh_ = false;  // latest_ not yet delivered
  CameraStats stats_;
};

}  // namespace lapfov::data
