#pragma once
// UDP bridge to a ROS-side controller (the paper's §III-A link: "the inference results consisting
// of tip position and corresponding depth were sent to the controller ... through UDP"; SPEC §9
// backend `udp`). One datagram per perception frame, fixed size, little-endian, versioned and
// checksummed:
//
//   offset size type    field
//        0    4 char[4] magic "LFTP"
//        4    2 u16     version (kTipPacketVersion = 1)
//        6    2 u16     total length in bytes (kTipPacketBytes = 76)
//        8    4 u32     sequence number (wraps)
//       12    8 f64     timestamp [s]: capture time of the frame, sender's clock
//       20    8 f64     tip u [px]          28  8 f64  tip v [px]      36  8 f64  tip depth [m]
//       44    8 f64     target u [px]       52  8 f64  target v [px]   60  8 f64  target depth [m]
//       68    4 u32     status bits (TipStatus)
//       72    4 u32     CRC-32 (IEEE 802.3, zlib.crc32) of bytes 0..71
//
// Python: struct.unpack('<4sHHIdddddddII', data); zlib.crc32(data[:72]) == the last field.
// Receivers reject truncated or over-long datagrams, a wrong magic/version/length, a bad CRC and
// non-finite numbers, and count each reason.
//
// \code
//   UdpSender tx("127.0.0.1", 5005);
//   TipPacket p; p.tip_u_px = 160; ...; tx.send(p);
//   UdpReceiver rx("127.0.0.1", 5005);        // bind
//   TipPacket q; if (rx.receive(q, 0.1) == PacketStatus::kOk) use(q);
// \endcode
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace lapfov::robot {

inline constexpr std::uint16_t kTipPacketVersion = 1;
inline constexpr std::size_t kTipPacketBytes = 76;

enum TipStatus : std::uint32_t {
  kTipValid = 1u << 0,       ///< a tip was detected in this frame
  kDepthValid = 1u << 1,     ///< the depth field holds an estimate
  kTargetValid = 1u << 2,    ///< the target fields hold a target
  kTargetChanged = 1u << 3,  ///< the view generator picked a new target this frame
  kReplay = 1u << 4,         ///< frame from a recording (video/folder/HDF5), not live
};

struct TipPacket {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  double tip_u_px = 0.0, tip_v_px = 0.0, tip_depth_m = 0.0;
  double target_u_px = 0.0, target_v_px = 0.0, target_depth_m = 0.0;
  std::uint32_t status = 0;
};

enum class PacketStatus : std::uint8_t {
  kOk,
  kTruncated,  ///< fewer than kTipPacketBytes bytes
  kBadLength,  ///< more bytes than kTipPacketBytes, or the length field disagrees
  kBadMagic,
  kBadVersion,
  kBadChecksum,
  kNonFinite,
  kTimeout,  ///< receive(): nothing arrived in time
  kSocketError,
};
const char* to_string(PacketStatus s) noexcept;

/// CRC-32 (IEEE 802.3 polynomial, reflected, as zlib.crc32).
std::uint32_t crc32(const std::uint8_t* data, std::size_t n) noexcept;

using TipPacketBytes = std::array<std::uint8_t, kTipPacketBytes>;
TipPacketBytes encode_tip_packet(const TipPacket& p) noexcept;
PacketStatus decode_tip_packet(const std::uint8_t* data, std::size_t n, TipPacket& out) noexcept;

/// Sends tip packets to host:port (IPv4). Throws std::runtime_error on a bad address.
class UdpSender {
 public:
  UdpSender(const std::string& host, int port);
  ~UdpSender();
  UdpSender(const UdpSender&) = delete;
  UdpSender& operator=(const UdpSender&) = delete;
  /// Encodes and sends; false if the datagram could not be sent.
  bool send(const TipPacket& p) noexcept;
  /// Sends raw bytes (tests, tools).
  bool send_raw(const std::uint8_t* data, std::size_t n) noexcept;

 private:
  int fd_ = -1;
  std::array<std::uint8_t, 16> addr_{};  // sockaddr_in
};

/// Receives tip packets on host:port (binds; port 0 picks a free port, see port()).
class UdpReceiver {
 public:
  UdpReceiver(const std::string& host, int port);
  ~UdpReceiver();
  UdpReceiver(const UdpReceiver&) = delete;
  UdpReceiver& operator=(const UdpReceiver&) = delete;
  int port() const noexcept { return port_; }
  /// Waits up to `timeout_s` for one datagram and decodes it.
  PacketStatus receive(TipPacket& out, double timeout_s) noexcept;
  /// Datagrams rejected so far, per reason (indexed by PacketStatus).
  std::uint64_t rejected(PacketStatus reason) const noexcept;

 private:
  int fd_ = -1;
  int port_ = 0;
  std::array<std::uint64_t, 9> rejected_{};
  std::array<std::uint8_t, 512> buf_{};
};

}  // namespace lapfov::robot
