#pragma once
// An ideal tool-tip sensor for the geometric closed loop (servo_sim): it captures the true tip
// pixel and depth at a camera rate, loses a capture with a given probability (or when the tip is
// outside the image), adds Gaussian noise and delivers each capture after a fixed latency.
//
//   lapfov::sim::TipSensor sensor(opts, seed);
//   const auto& m = sensor.step(t, true_px, true_depth, camera);   // latest delivered capture
#include <cstdint>
#include <deque>
#include <optional>
#include <random>

#include "lapfov/core/camera.hpp"

namespace lapfov::sim {

struct TipSensorOptions {
  double rate_hz = 0.0;        ///< captures per second; 0: one every step
  double noise_px = 0.0;       ///< pixel noise std [px]
  double noise_depth_m = 0.0;  ///< depth noise std [m]
  double delay_s = 0.0;        ///< latency from capture to delivery [s]
  double dropout = 0.0;        ///< probability a capture is lost, [0, 1)
  void validate() const;       ///< throws std::invalid_argument naming the flag
};

struct TipCapture {
  double t_capture_s = -1e9;  ///< when it was captured (-1e9: nothing delivered yet)
  Eigen::Vector2d px = Eigen::Vector2d::Zero();
  double depth_m = 0.0;
};

class TipSensor {
 public:
  TipSensor(const TipSensorOptions& options, unsigned seed);
  /// Advances to time t with the true tip (`px` nullopt: behind the camera); returns the latest
  /// capture delivered by t.
  const TipCapture& step(double t_s, const std::optional<Eigen::Vector2d>& px, double depth_m,
                         const core::PinholeCamera& camera);
  long captured() const { return captured_; }
  long dropped() const { return dropped_; }

 private:
  TipSensorOptions opt_;
  std::mt19937 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::uniform_real_distribution<double> uni_{0.0, 1.0};
  std::deque<TipCapture> in_flight_;  // captured, not yet delivered
  TipCapture latest_;
  double next_capture_t_ = 0.0;
  long captured_ = 0, dropped_ = 0;
};

}  // namespace lapfov::sim
