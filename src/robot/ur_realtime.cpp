#include "lapfov/robot/ur_realtime.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "lapfov/core/enum_names.hpp"
#include "socket_util.hpp"

namespace lapfov::robot {

const char* to_string(UrParseStatus s) noexcept {
  static constexpr const char* kNames[] = {"ok", "truncated", "too_short", "too_long",
                                           "non_finite"};
  return core::enum_name(s, kNames);
}

std::uint32_t read_be_u32(const std::uint8_t* p) noexcept {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

double read_be_f64(const std::uint8_t* p) noexcept {
  std::uint64_t u = 0;
  for (int i = 0; i < 8; ++i) u = (u << 8) | p[i];
  double v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

void write_be_u32(std::uint32_t v, std::uint8_t* p) noexcept {
  for (int i = 3; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v & 0xff);
}

void write_be_f64(double v, std::uint8_t* p) noexcept {
  std::uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  for (int i = 7; i >= 0; --i, u >>= 8) p[i] = static_cast<std::uint8_t>(u & 0xff);
}

UrParseStatus parse_ur_realtime(const std::uint8_t* data, std::size_t size,
                                UrRealtimeState& out) noexcept {
  if (size < 4) return UrParseStatus::kTruncated;
  const std::uint32_t len = read_be_u32(data);
  if (len < kUrMinMessageBytes) return UrParseStatus::kTooShort;
  if (len > kUrMaxMessageBytes) return UrParseStatus::kTooLong;
  if (size < len) return UrParseStatus::kTruncated;
  using O = UrRealtimeOffsets;
  UrRealtimeState s;
  s.message_bytes = len;
  s.time_s = read_be_f64(data + O::kTime);
  for (int i = 0; i < 6; ++i) {
    s.q_actual_rad(i) = read_be_f64(data + O::kQActual + 8 * i);
    s.qd_actual_radps(i) = read_be_f64(data + O::kQdActual + 8 * i);
    s.tool_vector_actual(i) = read_be_f64(data + O::kToolVectorActual + 8 * i);
  }
  s.robot_mode = read_be_f64(data + O::kRobotMode);
  s.safety_mode = read_be_f64(data + O::kSafetyMode);
  s.speed_scaling = read_be_f64(data + O::kSpeedScaling);
  s.program_state = read_be_f64(data + O::kProgramState);
  if (!std::isfinite(s.time_s) || !s.q_actual_rad.allFinite() || !s.qd_actual_radps.allFinite() ||
      !s.tool_vector_actual.allFinite() || !std::isfinite(s.robot_mode) ||
      !std::isfinite(s.safety_mode) || !std::isfinite(s.speed_scaling) ||
      !std::isfinite(s.program_state))
    return UrParseStatus::kNonFinite;
  out = s;
  return UrParseStatus::kOk;
}

std::size_t format_speedl(const Vec6& v, double accel, double time_s, char* buf,
                          std::size_t cap) noexcept {
  const int n = std::snprintf(buf, cap, "speedl([%.6f,%.6f,%.6f,%.6f,%.6f,%.6f],%.4f,%.4f)\n", v(0),
                              v(1), v(2), v(3), v(4), v(5), accel, time_s);
  if (n < 0 || static_cast<std::size_t>(n) >= cap) return 0;
  return static_cast<std::size_t>(n);
}

UrScriptOptions UrScriptOptions::for_loop(const std::string& host, int port, double period_s,
                                          double speedl_time_s, double stop_accel_mps2,
                                          const control::Ur5Model& ur5) {
  UrScriptOptions o;
  o.host = host;
  o.port = port;
  o.period_s = period_s;
  o.read_timeout_s = std::max(0.1, 4 * period_s);
  o.speedl_time_s = speedl_time_s;
  o.stop_accel_mps2 = stop_accel_mps2;
  o.ur5 = ur5;
  return o;
}

void UrScriptOptions::validate() const {
  if (host.empty()) throw std::invalid_argument("UrScriptOptions.host is empty");
  if (port <= 0 || port > 65535) throw std::invalid_argument("UrScriptOptions.port out of range");
  if (!(connect_timeout_s > 0.0)) throw std::invalid_argument("connect_timeout_s must be > 0");
  if (!(period_s > 0.0 && period_s <= 0.1))
    throw std::invalid_argument("UrScriptOptions.period_s must be in (0, 0.1] s");
  if (!(read_timeout_s >= 2.0 * period_s))
    throw std::invalid_argument("UrScriptOptions.read_timeout_s must be >= 2 periods");
  if (!(speedl_time_s >= 2.0 * period_s && speedl_time_s <= 0.5))
    throw std::invalid_argument("UrScriptOptions.speedl_time_s must be in [2 periods, 0.5 s]");
  if (!(speedl_accel_mps2 > 0.0 && stop_accel_mps2 > 0.0))
    throw std::invalid_argument("speedl/stop accelerations must be > 0");
  ur5.validate();
}

UrScriptRobot::UrScriptRobot(const UrScriptOptions& options) : options_(options) {
  options_.validate();
  const sockaddr_in addr = detail::make_ipv4(options_.host, options_.port);
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd_ < 0) throw std::runtime_error("socket(): " + std::string(std::strerror(errno)));
  // Non-blocking connect with a timeout, then back to blocking (reads use poll()).
  const int flags = ::fcntl(fd_, F_GETFL, 0);
  ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
  int rc = ::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  if (rc < 0 && errno == EINPROGRESS) {
    pollfd p{fd_, POLLOUT, 0};
    rc = ::poll(&p, 1, static_cast<int>(options_.connect_timeout_s * 1e3));
    int err = 0;
    socklen_t el = sizeof err;
    if (rc == 1) ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &el);
    if (rc != 1 || err != 0) {
      ::close(fd_);
      fd_ = -1;
      throw std::runtime_error(
          "cannot connect to the UR real-time interface at " + where + ": " +
          (rc == 0 ? std::string("timeout") : std::strerror(err ? err : errno)));
    }
  } else if (rc < 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("cannot connect to the UR real-time interface at " + where + ": " +
                             std::strerror(e));
  }
  ::fcntl(fd_, F_SETFL, flags);
  int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

UrScriptRobot::~UrScriptRobot() {
  if (fd_ >= 0) ::close(fd_);
}

bool UrScriptRobot::recv_exact(std::uint8_t* dst, std::size_t n, double timeout_s) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::size_t got = 0;
  while (got < n) {
    const double left =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0 || !detail::wait_readable(fd_, left)) return false;
    const ssize_t r = ::recv(fd_, dst + got, n - got, 0);
    if (r <= 0) {
      if (r < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      ::close(fd_);
      fd_ = -1;
      return false;
    }
    got += static_cast<std::size_t>(r);
  }
  return true;
}

bool UrScriptRobot::send_all(const char* data, std::size_t n) noexcept {
  std::size_t sent = 0;
  while (sent < n) {
    const ssize_t r = ::send(fd_, data + sent, n - sent, MSG_NOSIGNAL);
    if (r < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    sent += static_cast<std::size_t>(r);
  }
  return true;
}

BackendStatus UrScriptRobot::read_one(double timeout_s) noexcept {
  if (fd_ < 0) return BackendStatus::kDisconnected;
  // Framing: the 4-byte length, then the rest of the message.
  if (!recv_exact(buf_, 4, timeout_s))
    return fd_ < 0 ? BackendStatus::kDisconnected : BackendStatus::kTimeout;
  const std::uint32_t len = read_be_u32(buf_);
  if (len < kUrMinMessageBytes || len > kUrMaxMessageBytes) {
    // Unsupported version or a desynchronised stream: the rest cannot be framed. Drop the link.
    ++rejected_;
    ::close(fd_);
    fd_ = -1;
    return BackendStatus::kProtocolError;
  }
  if (!recv_exact(buf_ + 4, len - 4, options_.read_timeout_s)) {
    if (fd_ < 0) return BackendStatus::kDisconnected;
    // A message that stalls half way leaves the stream unframeable: drop the link.
    ++rejected_;
    ::close(fd_);
    fd_ = -1;
    return BackendStatus::kProtocolError;
  }
  UrRealtimeState m;
  if (parse_ur_realtime(buf_, len, m) != UrParseStatus::kOk) {
    ++rejected_;
    return BackendStatus::kProtocolError;
  }
  last_ = m;
  return BackendStatus::kOk;
}

BackendStatus UrScriptRobot::read_state(RobotState& s) noexcept {
  BackendStatus st = read_one(options_.read_timeout_s);
  if (st != BackendStatus::kOk) return st;
  // Latest-state policy: messages queued while the host was busy are old news; control on the
  // newest one (the controller keeps streaming whether or not we keep up).
  while (fd_ >= 0 && detail::wait_readable(fd_, 0.0)) {
    st = read_one(options_.read_timeout_s);
    if (st != BackendStatus::kOk) return st;
    ++skipped_;
  }
  const UrRealtimeState& m = last_;
  s.time_s = m.time_s;
  s.q_rad = m.q_actual_rad;
  s.qd_radps = m.qd_actual_radps;
  s.T_base_ee = control::ur5_forward(options_.ur5, m.q_actual_rad);
  s.speed_scaling = m.speed_scaling;
  s.robot_mode = static_cast<std::int32_t>(std::lround(m.robot_mode));
  s.safety_mode = static_cast<std::int32_t>(std::lround(m.safety_mode));
  return BackendStatus::kOk;
}

BackendStatus UrScriptRobot::command_twist(const Vec6& twist) noexcept {
  if (fd_ < 0) return BackendStatus::kDisconnected;
  if (!twist.allFinite()) return BackendStatus::kNonFinite;
  // The robot refuses motion outside RUNNING/NORMAL; say so instead of streaming into the void.
  if (last_.message_bytes != 0 &&
      (std::lround(last_.robot_mode) != 7 || std::lround(last_.safety_mode) != 1))
    return BackendStatus::kNotRunning;
  char line[256];
  const std::size_t n =
      format_speedl(twist, options_.speedl_accel_mps2, options_.speedl_time_s, line, sizeof line);
  if (n == 0 || !send_all(line, n)) return BackendStatus::kDisconnected;
  return BackendStatus::kOk;
}

void UrScriptRobot::stop() noexcept {
  if (fd_ < 0) return;
  char line[64];
  const int n = std::snprintf(line, sizeof line, "stopl(%.4f)\n", options_.stop_accel_mps2);
  if (n > 0) send_all(line, static_cast<std::size_t>(n));
  // Keep reading the state stream for a few periods before anything closes the socket: a close
  // with unread state in the receive buffer resets the connection (RST), and a controller that
  // has not read the stopl line yet drops it with the connection.
  RobotState s;
  const int periods = static_cast<int>(std::ceil(0.1 / options_.period_s));  // 0.1 s
  for (int i = 0; i < periods; ++i)
    if (read_state(s) != BackendStatus::kOk) break;
}

}  // namespace lapfov::robot
