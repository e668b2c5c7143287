#include "lapfov/data/pushed_camera.hpp"

#include <chrono>
#include <cmath>
#include <utility>

#include "lapfov/data/errors.hpp"

namespace lapfov::data {

PushedCamera::PushedCamera(cv::Size size, double rate_hz, std::string description,
                           double frame_timeout_s)
    : size_(size),
      rate_(rate_hz),
      timeout_s_(frame_timeout_s),
      description_(std::move(description)) {
  if (size.width < 1 || size.height < 1)
    throw DataError(description_ + ": frame size " + std::to_string(size.width) + "x" +
                    std::to_string(size.height) + " is empty");
  if (!(rate_hz > 0.0)) throw DataError(description_ + ": the frame rate must be > 0");
  if (!(frame_timeout_s > 0.0)) throw DataError(description_ + ": the frame timeout must be > 0");
  stats_.connected = true;
}

void PushedCamera::push(const SourceFrame& frame) {
  if (frame.rgb.type() != CV_8UC3 || frame.rgb.size() != size_)
    throw DataError(description_ + ": a " + std::to_string(frame.rgb.cols) + "x" +
                    std::to_string(frame.rgb.rows) + " frame (type " +
                    std::to_string(frame.rgb.type()) + "), the camera is " +
                    std::to_string(size_.width) + "x" + std::to_string(size_.height) + " RGB");
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!stats_.connected) return;  // closed: nothing more is delivered
    if (fresh_) ++stats_.dropped;
    frame.rgb.copyTo(latest_.rgb);
    latest_.index = stats_.captured++;
    latest_.segment = 0;
    latest_.stamp_s = std::isfinite(frame.stamp_s) ? frame.stamp_s : monotonic_s();
    latest_.has_pose = frame.has_pose;
    latest_.T_base_ee = frame.T_base_ee;
    latest_.gt_depth = frame.gt_depth.empty() ? cv::Mat() : frame.gt_depth.clone();
    latest_.gt_tip_mask = frame.gt_tip_mask.empty() ? cv::Mat() : frame.gt_tip_mask.clone();
    latest_.true_depth_m = frame.true_depth_m;
    fresh_ = true;
  }
  cv_.notify_all();
}

void PushedCamera::close(const std::string& reason) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!stats_.connected) return;
    stats_.connected = false;
    stats_.last_error = reason;
  }
  cv_.notify_all();
}

bool PushedCamera::grab(const FrameRequest&, SourceFrame& out) {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool got = cv_.wait_for(lock, std::chrono::duration<double>(timeout_s_),
                                [&] { return fresh_ || !stats_.connected; });
  if (!stats_.connected) {
    ++stats_.errors;
    return false;
  }
  if (!got) {
    ++stats_.errors;
    stats_.last_error = "no frame within " + std::to_string(timeout_s_) + " s";
    return false;
  }
  latest_.rgb.copyTo(out.rgb);
  out.index = latest_.index;
  out.segment = 0;
  out.stamp_s = latest_.stamp_s;
  out.has_pose = latest_.has_pose;
  out.T_base_ee = latest_.T_base_ee;
  out.gt_depth = latest_.gt_depth;
  out.gt_tip_mask = latest_.gt_tip_mask;
  out.true_depth_m = latest_.true_depth_m;
  fresh_ = false;
  ++stats_.delivered;
  return true;
}

CameraStats PushedCamera::stats() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace lapfov::data
