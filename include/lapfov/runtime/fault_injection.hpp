#pragma once
// Faults injected into a running Deployment (`deploy --inject KIND@TIME[:DURATION]`) through
// wrappers around its camera, its tip step and its robot backend; the real classes hold no fault
// code. Times are robot-clock seconds. What each fault does and what the loop must do about it
// (hold, stop and latch, stop and exit) is the fault table of docs/deploy.md.
//
//   FaultPlan plan({parse_fault("camera-freeze@5:2"), parse_fault("link-drop@8:0.5")});
//   auto cam = std::make_unique<FaultyFrameSource>(std::move(source), plan);
//   auto arm = std::make_unique<FaultyBackend>(std::move(backend), plan);
//   TipResult r = plan.process(step, frame, t);   // the tip step with its faults
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lapfov/data/frame_source.hpp"
#include "lapfov/robot/backend.hpp"
#include "lapfov/robot/udp_bridge.hpp"
#include "lapfov/runtime/tip_step.hpp"

namespace lapfov::runtime {

enum class FaultKind {
  kCameraFreeze,         ///< the camera repeats its last frame
  kCameraDisconnect,     ///< grab() fails; the camera is back after the duration
  kPerceptionException,  ///< the tip step throws (once, on the first frame in the window)
  kNanTip,               ///< the tip point is NaN
  kInfDepth,             ///< the tip depth is +Inf
  kSegmentAll,           ///< the segmenter marks every pixel
  kLinkDrop,             ///< no robot state arrives (read_state times out)
  kClockBack,            ///< the robot clock jumps back by DURATION seconds at TIME
  kProtectiveStop,       ///< the robot controller stops the arm and refuses commands (a UR
                         ///< protective or emergency stop: kNotRunning)
  kUdpBurst,  ///< each tip packet to the UDP receiver comes after a burst of malformed datagrams
              ///< (malformed_tip_datagrams); needs --backend udp
};

struct Fault {
  FaultKind kind = FaultKind::kCameraFreeze;
  double at_s = 0.0;        ///< robot time it starts [s]
  double duration_s = 1.0;  ///< how long it lasts [s] (kClockBack: the jump back)
  bool active(double t_s) const { return t_s >= at_s && t_s < at_s + duration_s; }
};

/// "KIND@TIME[:DURATION]", e.g. "camera-freeze@5:2" (DURATION defaults to 1 s). Throws
/// std::invalid_argument naming --inject and the spec.
Fault parse_fault(const std::string& spec);
const char* to_string(FaultKind k) noexcept;
std::string to_string(const Fault& f);  ///< back to the spec form

/// The faults of a run, queried by kind and time.
class FaultPlan {
 public:
  explicit FaultPlan(std::vector<Fault> faults = {});
  bool empty() const { return faults_.empty(); }
  const std::vector<Fault>& faults() const { return faults_; }
  /// The first fault of `kind` active at `t_s`, or null.
  const Fault* active(FaultKind kind, double t_s) const;
  /// The tip step with the tip-step faults of time `t_s` applied.
  TipResult process(TipStep& step, const data::SourceFrame& frame, double t_s);
  /// During a udp-burst fault at `t_s`, sends malformed_tip_datagrams(p) through `tx` (before
  /// the caller sends `p` itself); returns how many were sent, 0 outside the fault.
  int send_udp_burst(robot::UdpSender& tx, const robot::TipPacket& p, double t_s) const;

 private:
  std::vector<Fault> faults_;
  std::vector<bool> thrown_;  ///< per fault: kPerceptionException already raised
};

/// The malformed datagrams of a udp-burst, made from the valid packet `p`, each with the reason
/// robot::UdpReceiver refuses it: empty and cut short (kTruncated); one byte over, larger than a
/// receiver's buffer, and a length field of 75 with its checksum recomputed (kBadLength); a wrong
/// magic (kBadMagic); a flipped payload byte (kBadChecksum); version 2 (kBadVersion) and a NaN
/// depth (kNonFinite), checksums recomputed.
struct MalformedDatagram {
  std::vector<std::uint8_t> bytes;
  robot::PacketStatus refused_as;
};
std::vector<MalformedDatagram> malformed_tip_datagrams(const robot::TipPacket& p);

/// A camera with the camera faults of `plan` (it shares the plan: the caller keeps it alive).
class FaultyFrameSource final : public data::FrameSource {
 public:
  FaultyFrameSource(std::unique_ptr<data::FrameSource> inner, const FaultPlan& plan);
  bool grab(const data::FrameRequest& req, data::SourceFrame& out) override;
  bool skip() override { return inner_->skip(); }
  double nominal_rate_hz() const override { return inner_->nominal_rate_hz(); }
  long frame_count() const override { return inner_->frame_count(); }
  cv::Size frame_size() const override { return inner_->frame_size(); }
  bool recorded() const override { return inner_->recorded(); }
  std::string describe() const override { return inner_->describe() + " (faults injected)"; }

 private:
  std::unique_ptr<data::FrameSource> inner_;
  const FaultPlan& plan_;
  data::SourceFrame last_;  // kept only when the plan freezes the camera
  bool have_last_ = false;
  bool freezes_ = false;  // the plan has a camera-freeze fault
};

/// A robot backend with the robot faults of `plan`: during a link drop read_state() returns
/// kTimeout and commands are not passed on (the arm is halted, its clock runs on); after a clock
/// jump every time stamp is `duration_s` earlier; during a protective stop the state says so
/// (safety mode 3) and commands are refused with kNotRunning (the arm is held at rest).
/// noexcept and allocation-free like the backend.
class FaultyBackend final : public robot::RobotBackend {
 public:
  FaultyBackend(std::unique_ptr<robot::RobotBackend> inner, const FaultPlan& plan);
  const char* name() const noexcept override { return inner_->name(); }
  robot::BackendStatus read_state(robot::RobotState& state) noexcept override;
  robot::BackendStatus command_twist(const core::Vec6& twist_base_ee) noexcept override;
  void stop() noexcept override { inner_->stop(); }
  bool paces_itself() const noexcept override { return inner_->paces_itself(); }
  double period_s() const noexcept override { return inner_->period_s(); }
  robot::RobotBackend& inner() noexcept { return *inner_; }

 private:
  std::unique_ptr<robot::RobotBackend> inner_;
  const FaultPlan& plan_;
  double t_ = 0.0;        ///< the robot's own time of the last state
  bool linked_ = true;    ///< false while a link drop is on
  bool stopped_ = false;  ///< true while a protective stop is on
  double shift_s_ = 0.0;  ///< the clock jumps applied so far
  std::vector<bool> jumped_;
};

}  // namespace lapfov::runtime
