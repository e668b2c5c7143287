#include "lapfov/runtime/fault_injection.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "lapfov/core/enum_names.hpp"

namespace lapfov::runtime {

namespace {
constexpr const char* kFaultNames[] = {
    "camera-freeze", "camera-disconnect", "perception-exception", "nan-tip",         "inf-depth",
    "segment-all",   "link-drop",         "clock-back",           "protective-stop", "udp-burst"};

double parse_seconds(const std::string& text, const std::string& spec) {
  std::size_t used = 0;
  double v = NAN;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v) || v < 0.0)
    throw std::invalid_argument("--inject " + spec + ": '" + text +
                                "' is not a time >= 0 [s] (KIND@TIME[:DURATION])");
  return v;
}

// Byte offsets of the tip packet (include/lapfov/robot/udp_bridge.hpp's table).
constexpr std::size_t kVersionAt = 4, kLengthAt = 6, kDepthAt = 36, kCrcAt = 72;

void put_le(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i, v >>= 8) b[at + i] = static_cast<std::uint8_t>(v & 0xff);
}
// `b` with its checksum made right again (the fault is then in a field, not in transit).
std::vector<std::uint8_t> resealed(std::vector<std::uint8_t> b) {
  put_le(b, kCrcAt, robot::crc32(b.data(), kCrcAt), 4);
  return b;
}
}  // namespace

std::vector<MalformedDatagram> malformed_tip_datagrams(const robot::TipPacket& p) {
  using S = robot::PacketStatus;
  const robot::TipPacketBytes enc = robot::encode_tip_packet(p);
  const std::vector<std::uint8_t> good(enc.begin(), enc.end());
  std::vector<MalformedDatagram> out;
  out.push_back({{}, S::kTruncated});
  out.push_back({{good.begin(), good.begin() + 40}, S::kTruncated});
  std::vector<std::uint8_t> b = good;
  b.push_back(0);
  out.push_back({b, S::kBadLength});
  b = good;
  b.resize(1000, 0xAB);  // beyond the receiver's buffer: its real size still shows (MSG_TRUNC)
  out.push_back({b, S::kBadLength});
  b = good;
  put_le(b, kLengthAt, robot::kTipPacketBytes - 1, 2);
  out.push_back({resealed(b), S::kBadLength});
  b = good;
  b[0] = 'X';
  out.push_back({b, S::kBadMagic});
  b = good;
  b[20] ^= 0xFF;  // a bit error in transit: the checksum no longer matches
  out.push_back({b, S::kBadChecksum});
  b = good;
  put_le(b, kVersionAt, robot::kTipPacketVersion + 1, 2);
  out.push_back({resealed(b), S::kBadVersion});
  b = good;
  std::uint64_t nan_bits = 0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(&nan_bits, &nan, sizeof nan);
  put_le(b, kDepthAt, nan_bits, 8);
  out.push_back({resealed(b), S::kNonFinite});
  return out;
}

const char* to_string(FaultKind k) noexcept {
  return core::enum_name(k, kFaultNames);
}

Fault parse_fault(const std::string& spec) {
  const std::size_t at = spec.find('@');
  if (at == std::string::npos)
    throw std::invalid_argument("--inject " + spec + ": expected KIND@TIME[:DURATION]");
  Fault f;
  f.kind = core::enum_parse<FaultKind>(spec.substr(0, at), kFaultNames, "--inject");
  const std::string rest = spec.substr(at + 1);
  const std::size_t colon = rest.find(':');
  f.at_s = parse_seconds(rest.substr(0, colon), spec);
  if (colon != std::string::npos) f.duration_s = parse_seconds(rest.substr(colon + 1), spec);
  if (!(f.duration_s > 0.0))
    throw std::invalid_argument("--inject " + spec + ": the duration must be > 0");
  return f;
}

std::string to_string(const Fault& f) {
  std::ostringstream s;
  s << to_string(f.kind) << "@" << f.at_s << ":" << f.duration_s;
  return s.str();
}

FaultPlan::FaultPlan(std::vector<Fault> faults)
    : faults_(std::move(faults)), thrown_(faults_.size(), false) {}

const Fault* FaultPlan::active(FaultKind kind, double t_s) const {
  for (const Fault& f : faults_)
    if (f.kind == kind && f.active(t_s)) return &f;
  return nullptr;
}

int FaultPlan::send_udp_burst(robot::UdpSender& tx, const robot::TipPacket& p, double t_s) const {
  if (active(FaultKind::kUdpBurst, t_s) == nullptr) return 0;
  int sent = 0;
  for (const MalformedDatagram& d : malformed_tip_datagrams(p))
    sent += tx.send_raw(d.bytes.data(), d.bytes.size()) ? 1 : 0;
  return sent;
}

TipResult FaultPlan::process(TipStep& step, const data::SourceFrame& frame, double t_s) {
  for (std::size_t i = 0; i < faults_.size(); ++i)
    if (faults_[i].kind == FaultKind::kPerceptionException && faults_[i].active(t_s) &&
        !thrown_[i]) {
      thrown_[i] = true;
      throw std::runtime_error("injected fault " + to_string(faults_[i]));
    }
  TipResult r = active(FaultKind::kSegmentAll, t_s)
                    ? step.process_mask(frame, cv::Mat(frame.rgb.size(), CV_8UC1, cv::Scalar(1)))
                    : step.process(frame);
  if (r.found && active(FaultKind::kNanTip, t_s))
    r.px = cv::Point2d(std::numeric_limits<double>::quiet_NaN(), r.px.y);
  if (r.found && active(FaultKind::kInfDepth, t_s))
    r.depth_m = std::numeric_limits<double>::infinity();
  return r;
}

FaultyFrameSource::FaultyFrameSource(std::unique_ptr<data::FrameSource> inner,
                                     const FaultPlan& plan)
    : inner_(std::move(inner)), plan_(plan) {
  for (const Fault& f : plan_.faults()) freezes_ = freezes_ || f.kind == FaultKind::kCameraFreeze;
}

bool FaultyFrameSource::grab(const data::FrameRequest& req, data::SourceFrame& out) {
  // The inner source is always read, so a live camera keeps pacing the loop and its frame index
  // stays real while a camera fault hides or replaces what it delivered.
  const bool got = inner_->grab(req, out);
  if (plan_.active(FaultKind::kCameraDisconnect, req.t_s)) return false;
  if (!got) return false;
  if (!freezes_) return true;
  if (have_last_ && plan_.active(FaultKind::kCameraFreeze, req.t_s)) {
    // The same picture again (deep copies: the caller may write into its frame's buffers).
    out.rgb = last_.rgb.clone();
    out.segment = last_.segment;
    out.has_pose = last_.has_pose;
    out.T_base_ee = last_.T_base_ee;
    out.gt_depth = last_.gt_depth.clone();
    out.gt_tip_mask = last_.gt_tip_mask.clone();
    out.true_depth_m = last_.true_depth_m;
    return true;
  }
  last_ = out;
  last_.rgb = out.rgb.clone();
  last_.gt_depth = out.gt_depth.clone();
  last_.gt_tip_mask = out.gt_tip_mask.clone();
  have_last_ = true;
  return true;
}

FaultyBackend::FaultyBackend(std::unique_ptr<robot::RobotBackend> inner, const FaultPlan& plan)
    : inner_(std::move(inner)), plan_(plan), jumped_(plan.faults().size(), false) {}

robot::BackendStatus FaultyBackend::read_state(robot::RobotState& state) noexcept {
  const robot::BackendStatus s = inner_->read_state(state);
  if (s != robot::BackendStatus::kOk) return s;
  t_ = state.time_s;  // faults are scheduled on the robot's own clock, before any jump
  if (plan_.active(FaultKind::kLinkDrop, t_)) {
    // Nothing reaches the host, and the host's commands reach nothing: the arm halts (as a UR
    // does when speedl's t runs out) and its clock runs on.
    linked_ = false;
    inner_->command_twist(core::Vec6::Zero());
    return robot::BackendStatus::kTimeout;
  }
  linked_ = true;
  const std::vector<Fault>& all = plan_.faults();
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i].kind == FaultKind::kClockBack && !jumped_[i] && t_ >= all[i].at_s) {
      jumped_[i] = true;
      shift_s_ += all[i].duration_s;
    }
  state.time_s -= shift_s_;
  stopped_ = plan_.active(FaultKind::kProtectiveStop, t_) != nullptr;
  if (stopped_) state.safety_mode = 3;  // UR: PROTECTIVE_STOP
  return s;
}

robot::BackendStatus FaultyBackend::command_twist(const core::Vec6& twist_base_ee) noexcept {
  if (!linked_) return robot::BackendStatus::kTimeout;
  if (stopped_) {
    inner_->command_twist(core::Vec6::Zero());  // held at rest by the controller; time runs on
    return robot::BackendStatus::kNotRunning;
  }
  return inner_->command_twist(twist_base_ee);
}

}  // namespace lapfov::runtime
