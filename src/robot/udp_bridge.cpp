#include "lapfov/robot/udp_bridge.hpp"

#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "lapfov/core/enum_names.hpp"
#include "socket_util.hpp"

namespace lapfov::robot {

namespace {
constexpr std::uint8_t kMagic[4] = {'L', 'F', 'T', 'P'};
constexpr std::size_t kCrcOffset = kTipPacketBytes - 4;

void put_u16(std::uint16_t v, std::uint8_t* p) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xff);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint32_t v, std::uint8_t* p) noexcept {
  for (int i = 0; i < 4; ++i, v >>= 8) p[i] = static_cast<std::uint8_t>(v & 0xff);
}
void put_f64(double d, std::uint8_t* p) noexcept {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  for (int i = 0; i < 8; ++i, u >>= 8) p[i] = static_cast<std::uint8_t>(u & 0xff);
}
std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
double get_f64(const std::uint8_t* p) noexcept {
  std::uint64_t u = 0;
  for (int i = 7; i >= 0; --i) u = (u << 8) | p[i];
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}

struct CrcTable {
  std::uint32_t t[256];
  constexpr CrcTable() : t{} {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
  }
};
constexpr CrcTable kCrc;
}  // namespace

const char* to_string(PacketStatus s) noexcept {
  static constexpr const char* kNames[] = {"ok",         "truncated",   "bad_length",
                                           "bad_magic",  "bad_version", "bad_checksum",
                                           "non_finite", "timeout",     "socket_error"};
  return core::enum_name(s, kNames);
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t n) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = kCrc.t[(c ^ data[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

TipPacketBytes encode_tip_packet(const TipPacket& p) noexcept {
  TipPacketBytes b{};
  std::memcpy(b.data(), kMagic, 4);
  put_u16(kTipPacketVersion, b.data() + 4);
  put_u16(static_cast<std::uint16_t>(kTipPacketBytes), b.data() + 6);
  put_u32(p.sequence, b.data() + 8);
  const double f[7] = {p.stamp_s,     p.tip_u_px,    p.tip_v_px,      p.tip_depth_m,
                       p.target_u_px, p.target_v_px, p.target_depth_m};
  for (int i = 0; i < 7; ++i) put_f64(f[i], b.data() + 12 + 8 * i);
  put_u32(p.status, b.data() + 68);
  put_u32(crc32(b.data(), kCrcOffset), b.data() + kCrcOffset);
  return b;
}

PacketStatus decode_tip_packet(const std::uint8_t* d, std::size_t n, TipPacket& out) noexcept {
  if (n < kTipPacketBytes) return PacketStatus::kTruncated;
  if (n > kTipPacketBytes) return PacketStatus::kBadLength;
  if (std::memcmp(d, kMagic, 4) != 0) return PacketStatus::kBadMagic;
  // The checksum first: a version or length field is only meaningful in an intact datagram.
  if (crc32(d, kCrcOffset) != get_u32(d + kCrcOffset)) return PacketStatus::kBadChecksum;
  if (get_u16(d + 4) != kTipPacketVersion) return PacketStatus::kBadVersion;
  if (get_u16(d + 6) != kTipPacketBytes) return PacketStatus::kBadLength;
  TipPacket p;
  p.sequence = get_u32(d + 8);
  double f[7];
  for (int i = 0; i < 7; ++i) {
    f[i] = get_f64(d + 12 + 8 * i);
    if (!std::isfinite(f[i])) return PacketStatus::kNonFinite;
  }
  p.stamp_s = f[0];
  p.tip_u_px = f[1];
  p.tip_v_px = f[2];
  p.tip_depth_m = f[3];
  p.target_u_px = f[4];
  p.target_v_px = f[5];
  p.target_depth_m = f[6];
  p.status = get_u32(d + 68);
  out = p;
  return PacketStatus::kOk;
}

UdpSender::UdpSender(const std::string& host, int port) {
  static_assert(sizeof(sockaddr_in) <= 16, "sockaddr_in storage");
  const sockaddr_in a = detail::make_ipv4(host, port);
  std::memcpy(addr_.data(), &a, sizeof a);
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0) throw std::runtime_error("UDP socket(): " + std::string(std::strerror(errno)));
}

UdpSender::~UdpSender() {
  if (fd_ >= 0) ::close(fd_);
}

bool UdpSender::send_raw(const std::uint8_t* data, std::size_t n) noexcept {
  const ssize_t r = ::sendto(fd_, data, n, 0, reinterpret_cast<const sockaddr*>(addr_.data()),
                             sizeof(sockaddr_in));
  return r == static_cast<ssize_t>(n);
}

bool UdpSender::send(const TipPacket& p) noexcept {
  const TipPacketBytes b = encode_tip_packet(p);
  return send_raw(b.data(), b.size());
}

UdpReceiver::UdpReceiver(const std::string& host, int port) {
  const sockaddr_in a = detail::make_ipv4(host, port);
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0) throw std::runtime_error("UDP socket(): " + std::string(std::strerror(errno)));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("cannot bind UDP " + host + ":" + std::to_string(port) + ": " +
                             std::strerror(e));
  }
  sockaddr_in bound;
  socklen_t len = sizeof bound;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  port_ = ntohs(bound.sin_port);
}

UdpReceiver::~UdpReceiver() {
  if (fd_ >= 0) ::close(fd_);
}

PacketStatus UdpReceiver::receive(TipPacket& out, double timeout_s) noexcept {
  if (!detail::wait_readable(fd_, timeout_s)) return PacketStatus::kTimeout;
  const ssize_t n = ::recv(fd_, buf_.data(), buf_.size(), MSG_TRUNC);
  if (n < 0) return PacketStatus::kSocketError;
  // MSG_TRUNC: n is the datagram's real size even if it did not fit the buffer.
  const std::size_t size = static_cast<std::size_t>(n);
  const PacketStatus st =
      size > buf_.size() ? PacketStatus::kBadLength : decode_tip_packet(buf_.data(), size, out);
  if (st != PacketStatus::kOk) ++rejected_[static_cast<std::size_t>(st)];
  return st;
}

std::uint64_t UdpReceiver::rejected(PacketStatus reason) const noexcept {
  return rejected_[static_cast<std::size_t>(reason)];
}

}  // namespace lapfov::robot
