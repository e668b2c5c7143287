// The ideal tip sensor of servo_sim: delivery after the latency, the camera rate, dropouts and
// out-of-image tips counted, noise of the configured size, bad options refused.
#include <gtest/gtest.h>

#include <cmath>

#include "lapfov/sim/tip_sensor.hpp"

using namespace lapfov;

namespace {
const core::PinholeCamera kCam = core::PinholeCamera::from_hfov(640, 480, 1.2);
}

TEST(TipSensor, DeliversAfterTheDelayAtTheCameraRate) {
  sim::TipSensorOptions o;
  o.rate_hz = 10.0;
  o.delay_s = 0.05;
  sim::TipSensor s(o, 1);
  const Eigen::Vector2d px(320, 240);
  EXPECT_LT(s.step(0.0, px, 0.1, kCam).t_capture_s, -1.0);  // captured, not delivered yet
  EXPECT_LT(s.step(0.04, px, 0.1, kCam).t_capture_s, -1.0);
  EXPECT_EQ(s.step(0.05, px, 0.1, kCam).t_capture_s, 0.0);  // after the latency
  EXPECT_EQ(s.step(0.10, px, 0.1, kCam).t_capture_s, 0.0);  // the next capture, due at 0.15
  EXPECT_EQ(s.step(0.12, px, 0.1, kCam).t_capture_s, 0.0);
  EXPECT_NEAR(s.step(0.15, px, 0.1, kCam).t_capture_s, 0.1, 1e-12);
  EXPECT_EQ(s.captured(), 2);
  EXPECT_EQ(s.dropped(), 0);
}

TEST(TipSensor, CountsLostCapturesAndAddsNoiseOfTheGivenSize) {
  sim::TipSensorOptions o;
  o.dropout = 0.3;
  o.noise_px = 2.0;
  sim::TipSensor s(o, 7);
  double sum2 = 0.0;
  long n = 0;
  double last_t = -1.0;
  for (int k = 0; k < 4000; ++k) {
    const sim::TipCapture& c = s.step(k * 0.01, Eigen::Vector2d(320, 240), 0.1, kCam);
    if (c.t_capture_s > last_t) {
      last_t = c.t_capture_s;
      sum2 += (c.px - Eigen::Vector2d(320, 240)).squaredNorm();
      ++n;
    }
  }
  EXPECT_EQ(s.captured(), 4000);
  EXPECT_NEAR(s.dropped() / 4000.0, 0.3, 0.03);
  EXPECT_EQ(n, 4000 - s.dropped());
  EXPECT_NEAR(std::sqrt(sum2 / (2.0 * n)), 2.0, 0.1);  // per-axis std
  // A tip outside the image, or behind the camera, is a lost capture.
  sim::TipSensor clean({}, 1);
  clean.step(0.0, Eigen::Vector2d(-50, 10), 0.1, kCam);
  clean.step(0.01, std::nullopt, 0.1, kCam);
  EXPECT_EQ(clean.dropped(), 2);
  sim::TipSensorOptions bad;
  bad.dropout = 1.0;
  EXPECT_THROW(sim::TipSensor(bad, 1), std::invalid_argument);
  bad.dropout = 0.0;
  bad.delay_s = -0.1;
  EXPECT_THROW(sim::TipSensor(bad, 1), std::invalid_argument);
}
