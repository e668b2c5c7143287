// Faults injected into the running loop: the spec parser, the camera and robot wrappers on their
// own, and Deployment runs on the simulator with each kind of outcome (hold and resume, stop and
// exit) checked from the run log.
#include <gtest/gtest.h>

#include <cmath>

#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/runtime/deployment.hpp"
#include "lapfov/runtime/fault_injection.hpp"

using namespace lapfov;
using runtime::FaultKind;

namespace {
// A camera of numbered grey frames.
class CountingSource final : public data::FrameSource {
 public:
  bool grab(const data::FrameRequest&, data::SourceFrame& out) override {
    out.rgb = cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(static_cast<double>(n_ % 200)));
    out.index = n_++;
    return true;
  }
  double nominal_rate_hz() const override { return 10; }
  long frame_count() const override { return -1; }
  cv::Size frame_size() const override { return {8, 8}; }
  bool recorded() const override { return false; }
  std::string describe() const override { return "counting"; }

 private:
  long n_ = 0;
};

// The simulated clock by default: the faults fall on the same frames and ticks however loaded
// the machine is.
runtime::DeployConfig faulty_run(std::vector<std::string> specs, double duration_s,
                                 runtime::ClockKind clock = runtime::ClockKind::kSimulated) {
  runtime::DeployConfig c;
  c.masks = runtime::MaskSource::kGroundTruth;
  c.script.motion = sim::ToolMotion::kStatic;
  c.duration_s = duration_s;
  c.clock = clock;
  if (clock == runtime::ClockKind::kWall) c.time_scale = 2.0;
  for (const std::string& s : specs) c.inject.push_back(runtime::parse_fault(s));
  return c;
}

double speed(const runtime::TickRecord& r) {
  return r.cmd.head<3>().norm();
}
}  // namespace

TEST(FaultInjection, SpecsParseAndRoundTripAndBadOnesAreNamed) {
  const runtime::Fault f = runtime::parse_fault("camera-freeze@5:2.5");
  EXPECT_EQ(f.kind, FaultKind::kCameraFreeze);
  EXPECT_EQ(f.at_s, 5.0);
  EXPECT_EQ(f.duration_s, 2.5);
  EXPECT_TRUE(f.active(5.0));
  EXPECT_FALSE(f.active(7.5));
  EXPECT_EQ(runtime::parse_fault(runtime::to_string(f)).duration_s, 2.5);
  EXPECT_EQ(runtime::parse_fault("link-drop@1").duration_s, 1.0);  // the default duration
  for (const char* bad : {"camera-freeze", "freeze@1", "nan-tip@x", "nan-tip@1:0", "nan-tip@-1",
                          "nan-tip@1:2:3", "inf-depth@1s"}) {
    try {
      runtime::parse_fault(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("--inject"), std::string::npos) << e.what();
    }
  }
}

// A udp-burst is made of datagrams a receiver must refuse, each for a known reason (the reasons
// ctest's Deploy.UdpBurst test counts at a real receiver); it needs a UDP link to go into.
TEST(FaultInjection, UdpBurstDatagramsAreEachRefusedForTheirReason) {
  robot::TipPacket p;
  p.sequence = 7;
  p.stamp_s = 1.5;
  p.tip_u_px = 160;
  p.tip_depth_m = 0.09;
  p.status = robot::kTipValid | robot::kDepthValid;
  const auto burst = runtime::malformed_tip_datagrams(p);
  EXPECT_EQ(burst.size(), 9u);
  for (const runtime::MalformedDatagram& d : burst) {
    robot::TipPacket out;
    out.sequence = 99;
    EXPECT_EQ(robot::decode_tip_packet(d.bytes.data(), d.bytes.size(), out), d.refused_as)
        << d.bytes.size() << " bytes, expected " << robot::to_string(d.refused_as);
    EXPECT_EQ(out.sequence, 99u);  // nothing decoded
  }
  const auto enc = robot::encode_tip_packet(p);
  robot::TipPacket back;
  EXPECT_EQ(robot::decode_tip_packet(enc.data(), enc.size(), back), robot::PacketStatus::kOk);
  EXPECT_EQ(runtime::parse_fault("udp-burst@2:3").kind, FaultKind::kUdpBurst);
  runtime::DeployConfig c;
  c.inject = {runtime::parse_fault("udp-burst@1")};
  EXPECT_THROW(c.validate(), std::invalid_argument);  // the sim backend has no UDP link
  c.backend = runtime::BackendKind::kUdp;
  EXPECT_NO_THROW(c.validate());
}

TEST(FaultInjection, CameraWrapperFreezesAndDisconnects) {
  const runtime::FaultPlan plan(
      {runtime::parse_fault("camera-freeze@1:1"), runtime::parse_fault("camera-disconnect@3:1")});
  runtime::FaultyFrameSource cam(std::make_unique<CountingSource>(), plan);
  data::SourceFrame a, b;
  ASSERT_TRUE(cam.grab({0.5, {}}, a));
  // Frozen: the same picture again, under the source's own next frame index (the inner source is
  // still read, so a live camera keeps its pace and its count).
  ASSERT_TRUE(cam.grab({1.2, {}}, b));
  EXPECT_EQ(b.index, a.index + 1);
  EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  ASSERT_TRUE(cam.grab({2.5, {}}, b));  // thawed: a new picture
  EXPECT_EQ(b.index, a.index + 2);
  EXPECT_GT(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  EXPECT_FALSE(cam.grab({3.5, {}}, b));  // disconnected: the frame read is not delivered
  ASSERT_TRUE(cam.grab({4.0, {}}, b));   // back
  EXPECT_EQ(b.index, a.index + 4);
}

TEST(FaultInjection, RobotWrapperDropsTheLinkAndTurnsTheClockBack) {
  const runtime::FaultPlan plan(
      {runtime::parse_fault("link-drop@0.1:0.05"), runtime::parse_fault("clock-back@0.3:0.2")});
  robot::SimRobotOptions so;
  so.q0_rad = core::Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
  runtime::FaultyBackend arm(std::make_unique<robot::SimRobot>(so), plan);
  robot::RobotState s;
  long timeouts = 0;
  double last = -1.0;
  bool went_back = false;
  for (int k = 0; k < 60; ++k) {
    const robot::BackendStatus st = arm.read_state(s);
    if (st == robot::BackendStatus::kTimeout) {
      ++timeouts;
      EXPECT_EQ(arm.command_twist(core::Vec6::Constant(0.01)), robot::BackendStatus::kTimeout);
      continue;
    }
    ASSERT_EQ(st, robot::BackendStatus::kOk);
    went_back = went_back || s.time_s < last;
    last = s.time_s;
    arm.command_twist(core::Vec6::Zero());
  }
  EXPECT_NEAR(timeouts, 0.05 / so.period_s, 1.0);
  EXPECT_TRUE(went_back);
}

TEST(FaultInjection, PerceptionFaultsHoldTheArmAndTheLoopResumes) {
  // Faults the loop rides out: each detected within a frame, the arm held at rest (commands
  // ramped to zero), the loop back on the tip when it ends, and every tick logged.
  const runtime::DeployConfig c =
      faulty_run({"camera-freeze@1.0:0.6", "nan-tip@2.0:0.6", "segment-all@3.0:0.6",
                  "camera-disconnect@4:0.6", "link-drop@5.0:0.1"},
                 6.0);
  runtime::Deployment dep(c);
  const runtime::RunLog log = dep.run();
  EXPECT_EQ(log.failure, "");
  EXPECT_EQ(log.stop_reason, "duration");
  ASSERT_EQ(static_cast<long>(log.ticks.size()), c.ticks());
  EXPECT_GT(log.frozen_frames, 0);
  EXPECT_GT(log.invalid_frames, 1);  // NaN tips and the all-pixels masks
  EXPECT_GT(log.camera_errors, 0);
  EXPECT_NEAR(log.backend_errors, 0.1 * c.rate_hz, 2.0);
  long invalid_ticks = 0, backend_ticks = 0;
  for (std::size_t k = 1; k < log.ticks.size(); ++k) {
    const runtime::TickRecord& r = log.ticks[k];
    ASSERT_NEAR(r.t - log.ticks[k - 1].t, 0.008, 1e-9) << k;  // every tick, in order
    ASSERT_TRUE(r.cmd.allFinite());
    invalid_ticks += (r.events & runtime::kEventMeasurementInvalid) != 0;
    backend_ticks += (r.events & runtime::kEventBackendError) != 0;
    if (r.events & runtime::kEventBackendError) {
      EXPECT_EQ(r.cmd.norm(), 0.0);
    } else if (log.ticks[k - 1].events & runtime::kEventBackendError) {
      // The link is back: the command ramps up from rest at the acceleration limits.
      EXPECT_LE(r.cmd.head<3>().norm(), c.limits.max_linear_accel_mps2 * 0.008 * (1 + 1e-9));
      EXPECT_LE(r.cmd.tail<3>().norm(), c.limits.max_angular_accel_radps2 * 0.008 * (1 + 1e-9));
    }
  }
  EXPECT_GT(invalid_ticks, 0);
  EXPECT_EQ(backend_ticks, log.backend_errors);
  EXPECT_EQ(log.safety_fault, "none");  // no NaN reached the limiter
  // Held: at rest by the end of each perception fault's window.
  for (double t_end : {1.6, 2.6, 3.6, 4.6}) {
    const auto k = static_cast<std::size_t>(std::lround(t_end / 0.008)) - 1;
    EXPECT_EQ(speed(log.ticks[k]), 0.0) << "at " << t_end << " s";
  }
}

TEST(FaultInjection, ExceptionClockLinkLossAndProtectiveStopStopTheArmAndEndTheRun) {
  for (const char* spec : {"perception-exception@1.5", "clock-back@1.5:0.5", "link-drop@1.5:2",
                           "protective-stop@1.5:1"}) {
    const runtime::DeployConfig c = faulty_run({spec}, 4.0);
    runtime::Deployment dep(c);
    const runtime::RunLog log = dep.run();
    EXPECT_FALSE(log.failure.empty()) << spec;
    ASSERT_FALSE(log.ticks.empty());
    EXPECT_LT(static_cast<long>(log.ticks.size()), c.ticks()) << spec;  // ended early
    EXPECT_EQ(speed(log.ticks.back()), 0.0) << spec;                    // at rest
    EXPECT_EQ(log.ticks.back().cmd.tail<3>().norm(), 0.0) << spec;
    EXPECT_GE(static_cast<double>(log.ticks.size()), 1.5 * c.rate_hz) << spec;  // ran until it
  }
}

TEST(FaultInjection, AFailingLogSinkStopsTheArmAndEndsTheRun) {
  // A log that cannot be kept (disk full) is a failure: the arm is ramped to rest and stopped.
  struct FullDisk final : runtime::RunLogSink {
    long calls = 0;
    void ticks(const runtime::TickRecord*, std::size_t) override {
      if (++calls == 3) throw std::runtime_error("no space left on device");
    }
    void frames(const runtime::FrameStat*, std::size_t) override {}
    void flush() override {}
  } sink;
  // Wall time: the sink is called about every flush period of wall time.
  runtime::Deployment dep(faulty_run({}, 6.0, runtime::ClockKind::kWall));
  runtime::RunHooks hooks;
  hooks.sink = &sink;
  const runtime::RunLog log = dep.run(hooks);
  EXPECT_EQ(log.failure, "log writer: no space left on device");
  EXPECT_EQ(log.stop_reason, "log writer failure");
  ASSERT_FALSE(log.ticks.empty());
  EXPECT_LT(static_cast<long>(log.ticks.size()), dep.config().ticks());
  EXPECT_EQ(log.ticks.back().cmd.norm(), 0.0);
  EXPECT_EQ(sink.calls, 3);  // nothing more is handed to a failed sink
}
