#include "lapfov/sim/tip_sensor.hpp"

#include <stdexcept>

namespace lapfov::sim {

void TipSensorOptions::validate() const {
  if (!(dropout >= 0.0 && dropout < 1.0)) throw std::invalid_argument("--dropout in [0, 1)");
  if (!(noise_px >= 0.0 && noise_depth_m >= 0.0 && delay_s >= 0.0 && rate_hz >= 0.0))
    throw std::invalid_argument("noise, delay and camera rate must be >= 0");
}

TipSensor::TipSensor(const TipSensorOptions& options, unsigned seed) : opt_(options), rng_(seed) {
  opt_.validate();
}

const TipCapture& TipSensor::step(double t, const std::optional<Eigen::Vector2d>& px,
                                  double depth_m, const core::PinholeCamera& camera) {
  if (opt_.rate_hz <= 0.0 || t + 1e-12 >= next_capture_t_) {
    if (opt_.rate_hz > 0.0) next_capture_t_ += 1.0 / opt_.rate_hz;
    ++captured_;
    if (!(px && camera.in_image(*px)) || uni_(rng_) < opt_.dropout) {
      ++dropped_;
    } else {
      TipCapture m;
      m.t_capture_s = t;
      m.px = *px + opt_.noise_px * Eigen::Vector2d(gauss_(rng_), gauss_(rng_));
      m.depth_m = depth_m + opt_.noise_depth_m * gauss_(rng_);
      in_flight_.push_back(m);
    }
  }
  while (!in_flight_.empty() && in_flight_.front().t_capture_s + opt_.delay_s <= t + 1e-12) {
    latest_ = in_flight_.front();
    in_flight_.pop_front();
  }
  return latest_;
}

}  // namespace lapfov::sim
