#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "lapfov/robot/udp_bridge.hpp"

using namespace lapfov::robot;

namespace {
TipPacket sample() {
  TipPacket p;
  p.sequence = 0xA1B2C3D4u;
  p.stamp_s = 12.345678901;
  p.tip_u_px = 161.25;
  p.tip_v_px = 97.5;
  p.tip_depth_m = 0.0934;
  p.target_u_px = 160.0;
  p.target_v_px = 128.0;
  p.target_depth_m = 0.10;
  p.status = kTipValid | kDepthValid | kTargetValid;
  return p;
}
void expect_equal(const TipPacket& a, const TipPacket& b) {
  EXPECT_EQ(a.sequence, b.sequence);
  EXPECT_EQ(a.stamp_s, b.stamp_s);
  EXPECT_EQ(a.tip_u_px, b.tip_u_px);
  EXPECT_EQ(a.tip_v_px, b.tip_v_px);
  EXPECT_EQ(a.tip_depth_m, b.tip_depth_m);
  EXPECT_EQ(a.target_u_px, b.target_u_px);
  EXPECT_EQ(a.target_v_px, b.target_v_px);
  EXPECT_EQ(a.target_depth_m, b.target_depth_m);
  EXPECT_EQ(a.status, b.status);
}
// Rewrites the CRC so a deliberately altered field reaches the later checks.
void reseal(TipPacketBytes& b) {
  const std::uint32_t c = crc32(b.data(), kTipPacketBytes - 4);
  for (int i = 0; i < 4; ++i) b[kTipPacketBytes - 4 + i] = static_cast<std::uint8_t>(c >> (8 * i));
}
}  // namespace

TEST(UdpBridge, Crc32MatchesTheStandardCheckValue) {
  const char* s = "123456789";  // CRC-32/ISO-HDLC check value (zlib.crc32)
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(s), 9), 0xCBF43926u);
  EXPECT_EQ(crc32(nullptr, 0), 0u);
}

TEST(UdpBridge, RoundTripIsBitExactAndTheLayoutIsAsDocumented) {
  const TipPacket p = sample();
  const TipPacketBytes b = encode_tip_packet(p);
  EXPECT_EQ(std::memcmp(b.data(), "LFTP", 4), 0);
  EXPECT_EQ(b[4], 1);  // version, little-endian u16
  EXPECT_EQ(b[5], 0);
  EXPECT_EQ(b[6], kTipPacketBytes);
  EXPECT_EQ(b[8], 0xD4);  // sequence, little-endian
  double tip_u;
  std::memcpy(&tip_u, b.data() + 20, 8);  // host is little-endian x86/ARM
  EXPECT_EQ(tip_u, p.tip_u_px);
  TipPacket q;
  ASSERT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kOk);
  expect_equal(p, q);
}

namespace {
// Little-endian bytes of an unsigned value / of a double's IEEE-754 bit pattern, computed by
// shifting, so the expectation does not depend on the host's byte order.
std::vector<std::uint8_t> le_bytes(std::uint64_t v, std::size_t n) {
  std::vector<std::uint8_t> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
  return out;
}
std::vector<std::uint8_t> le_f64(double d) {
  std::uint64_t bits;
  static_assert(sizeof bits == sizeof d, "f64");
  std::memcpy(&bits, &d, 8);
  return le_bytes(bits, 8);
}
std::vector<std::uint8_t> slice(const TipPacketBytes& b, std::size_t off, std::size_t n) {
  return std::vector<std::uint8_t>(b.begin() + static_cast<std::ptrdiff_t>(off),
                                   b.begin() + static_cast<std::ptrdiff_t>(off + n));
}
// One documented field: offset, size, and the expected little-endian bytes.
struct Field {
  const char* name;
  std::size_t offset, size;
  std::vector<std::uint8_t> bytes;
};
// Every field with a distinct value (no two doubles share a byte pattern; every byte of the
// sequence and status differs), so a swapped or shifted field cannot match by accident.
TipPacket distinct() {
  TipPacket p = sample();
  p.sequence = 0x0A0B0C0Du;
  p.stamp_s = 1234.5678125;
  p.target_u_px = -3.75;
  p.target_v_px = 255.125;
  p.target_depth_m = 0.1175;
  p.status = 0x1F000000u | kTipValid | kDepthValid | kTargetValid | kTargetChanged | kReplay;
  return p;
}
std::vector<Field> documented_fields(const TipPacket& p) {
  // docs/deploy.md "UDP tip packet, version 1" / udp_bridge.hpp, '<4sHHIdddddddII'.
  return {
      {"magic", 0, 4, {'L', 'F', 'T', 'P'}},
      {"version", 4, 2, le_bytes(1, 2)},
      {"length", 6, 2, le_bytes(76, 2)},
      {"sequence", 8, 4, le_bytes(p.sequence, 4)},
      {"stamp_s", 12, 8, le_f64(p.stamp_s)},
      {"tip_u_px", 20, 8, le_f64(p.tip_u_px)},
      {"tip_v_px", 28, 8, le_f64(p.tip_v_px)},
      {"tip_depth_m", 36, 8, le_f64(p.tip_depth_m)},
      {"target_u_px", 44, 8, le_f64(p.target_u_px)},
      {"target_v_px", 52, 8, le_f64(p.target_v_px)},
      {"target_depth_m", 60, 8, le_f64(p.target_depth_m)},
      {"status", 68, 4, le_bytes(p.status, 4)},
  };
}
}  // namespace

TEST(UdpBridge, EveryFieldSitsAtItsDocumentedOffsetSizeAndByteOrder) {
  const TipPacket p = distinct();
  const TipPacketBytes b = encode_tip_packet(p);
  static_assert(kTipPacketBytes == 76, "documented total length");
  ASSERT_EQ(b.size(), 76u);
  const std::vector<Field> fields = documented_fields(p);
  // The fields tile bytes 0..71 with no gap or overlap; the CRC takes the last four.
  std::size_t next = 0;
  for (const Field& f : fields) {
    EXPECT_EQ(f.offset, next) << f.name;
    ASSERT_EQ(f.bytes.size(), f.size) << f.name;
    next = f.offset + f.size;
  }
  EXPECT_EQ(next, 72u);
  for (const Field& f : fields) EXPECT_EQ(slice(b, f.offset, f.size), f.bytes) << f.name;
  // The CRC field: CRC-32 of exactly bytes 0..71, little-endian, at 72..75.
  const std::uint32_t crc = crc32(b.data(), 72);
  EXPECT_EQ(slice(b, 72, 4), le_bytes(crc, 4));
  EXPECT_NE(crc32(b.data(), 71), crc);  // coverage ends at byte 71, not earlier...
  EXPECT_NE(crc32(b.data(), 76), crc);  // ...and does not include the CRC itself
  // The whole datagram, byte for byte, as Python's struct.pack('<4sHHIdddddddII', ...) builds it.
  std::vector<std::uint8_t> expected;
  for (const Field& f : fields) expected.insert(expected.end(), f.bytes.begin(), f.bytes.end());
  const std::vector<std::uint8_t> c = le_bytes(crc, 4);
  expected.insert(expected.end(), c.begin(), c.end());
  EXPECT_EQ(std::vector<std::uint8_t>(b.begin(), b.end()), expected);
  TipPacket q;
  ASSERT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kOk);
  expect_equal(p, q);
}

TEST(UdpBridge, ChangingOneFieldChangesOnlyItsBytesAndTheCrc) {
  const TipPacket base = distinct();
  const TipPacketBytes b0 = encode_tip_packet(base);
  // Each packet field altered alone: only its documented byte range (and the CRC) may differ,
  // and the decoder reads it back from there.
  struct Alter {
    const char* name;
    std::size_t offset, size;
    void (*apply)(TipPacket&);
  };
  const Alter alters[] = {
      {"sequence", 8, 4, [](TipPacket& p) { p.sequence ^= 0xFFFFFFFFu; }},
      {"stamp_s", 12, 8, [](TipPacket& p) { p.stamp_s = -p.stamp_s * 3.0; }},
      {"tip_u_px", 20, 8, [](TipPacket& p) { p.tip_u_px = -p.tip_u_px * 3.0; }},
      {"tip_v_px", 28, 8, [](TipPacket& p) { p.tip_v_px = -p.tip_v_px * 3.0; }},
      {"tip_depth_m", 36, 8, [](TipPacket& p) { p.tip_depth_m = -p.tip_depth_m * 3.0; }},
      {"target_u_px", 44, 8, [](TipPacket& p) { p.target_u_px = -p.target_u_px * 3.0; }},
      {"target_v_px", 52, 8, [](TipPacket& p) { p.target_v_px = -p.target_v_px * 3.0; }},
      {"target_depth_m", 60, 8, [](TipPacket& p) { p.target_depth_m = -p.target_depth_m * 3.0; }},
      {"status", 68, 4, [](TipPacket& p) { p.status ^= 0xFFFFFFFFu; }},
  };
  int checked = 0;
  for (const Alter& a : alters) {
    TipPacket p = base;
    a.apply(p);
    const TipPacketBytes b = encode_tip_packet(p);
    int changed_in_field = 0;
    for (std::size_t i = 0; i < 72; ++i) {
      const bool inside = i >= a.offset && i < a.offset + a.size;
      if (!inside) {
        EXPECT_EQ(b[i], b0[i]) << a.name << " leaked into byte " << i;
      }
      changed_in_field += inside && b[i] != b0[i];
    }
    EXPECT_GT(changed_in_field, 0) << a.name;
    EXPECT_NE(slice(b, 72, 4), slice(b0, 72, 4)) << a.name << ": CRC did not change";
    // The altered field's bytes spliced into the base packet (resealed) decode as that field.
    TipPacketBytes spliced = b0;
    std::memcpy(spliced.data() + a.offset, b.data() + a.offset, a.size);
    reseal(spliced);
    EXPECT_EQ(spliced, b) << a.name;
    TipPacket q;
    ASSERT_EQ(decode_tip_packet(spliced.data(), spliced.size(), q), PacketStatus::kOk) << a.name;
    expect_equal(p, q);
    ++checked;
  }
  EXPECT_EQ(checked, 9);  // every non-constant field
  // Every byte the CRC covers matters: a change in any one of bytes 0..71 without resealing is a
  // bad packet, while the packet is only ever 76 bytes.
  int covered = 0;
  for (std::size_t i = 0; i < 72; ++i) {
    TipPacketBytes b = b0;
    b[i] ^= 0x5A;
    covered += crc32(b.data(), 72) != crc32(b0.data(), 72);
  }
  EXPECT_EQ(covered, 72);
}

TEST(UdpBridge, RejectsTruncatedOverlongCorruptAndForeignPackets) {
  const TipPacketBytes good = encode_tip_packet(sample());
  TipPacket q;
  for (std::size_t n = 0; n < kTipPacketBytes; n += 7)
    EXPECT_EQ(decode_tip_packet(good.data(), n, q), PacketStatus::kTruncated) << n;
  std::uint8_t longer[kTipPacketBytes + 1] = {};
  std::memcpy(longer, good.data(), good.size());
  EXPECT_EQ(decode_tip_packet(longer, sizeof longer, q), PacketStatus::kBadLength);
  // Every single-bit flip anywhere in the packet is caught.
  int caught = 0;
  for (std::size_t byte = 0; byte < kTipPacketBytes; ++byte)
    for (int bit = 0; bit < 8; ++bit) {
      TipPacketBytes b = good;
      b[byte] ^= static_cast<std::uint8_t>(1u << bit);
      caught += decode_tip_packet(b.data(), b.size(), q) != PacketStatus::kOk;
    }
  EXPECT_EQ(caught, static_cast<int>(8 * kTipPacketBytes));
  {
    TipPacketBytes b = good;
    b[30] ^= 0x10;
    EXPECT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kBadChecksum);
  }
  {
    TipPacketBytes b = good;
    b[4] = 2;  // version 2, correctly sealed
    reseal(b);
    EXPECT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kBadVersion);
  }
  {
    TipPacketBytes b = good;
    b[6] = 80;  // length field disagrees with the datagram
    reseal(b);
    EXPECT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kBadLength);
  }
  {
    TipPacketBytes b = good;
    b[0] = 'X';
    reseal(b);
    EXPECT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kBadMagic);
  }
  {
    TipPacket p = sample();
    p.tip_depth_m = std::numeric_limits<double>::quiet_NaN();
    const TipPacketBytes b = encode_tip_packet(p);
    EXPECT_EQ(decode_tip_packet(b.data(), b.size(), q), PacketStatus::kNonFinite);
  }
  // The output is untouched by a rejected packet.
  TipPacket untouched;
  untouched.sequence = 7;
  TipPacketBytes b = good;
  b[40] ^= 1;
  decode_tip_packet(b.data(), b.size(), untouched);
  EXPECT_EQ(untouched.sequence, 7u);
}

TEST(UdpBridge, LoopbackDeliversGoodPacketsAndCountsRejections) {
  UdpReceiver rx("127.0.0.1", 0);
  ASSERT_GT(rx.port(), 0);
  UdpSender tx("127.0.0.1", rx.port());
  TipPacket p = sample();
  for (std::uint32_t i = 0; i < 20; ++i) {
    p.sequence = i;
    p.stamp_s = 0.033 * i;
    ASSERT_TRUE(tx.send(p));
    TipPacket q;
    ASSERT_EQ(rx.receive(q, 1.0), PacketStatus::kOk);
    expect_equal(p, q);
  }
  const TipPacketBytes good = encode_tip_packet(p);
  ASSERT_TRUE(tx.send_raw(good.data(), 40));  // truncated
  TipPacketBytes bad = good;
  bad[50] ^= 0x01;
  ASSERT_TRUE(tx.send_raw(bad.data(), bad.size()));  // corrupt
  std::uint8_t big[600] = {};
  ASSERT_TRUE(tx.send_raw(big, sizeof big));  // larger than the receive buffer
  TipPacket q;
  EXPECT_EQ(rx.receive(q, 1.0), PacketStatus::kTruncated);
  EXPECT_EQ(rx.receive(q, 1.0), PacketStatus::kBadChecksum);
  EXPECT_EQ(rx.receive(q, 1.0), PacketStatus::kBadLength);
  EXPECT_EQ(rx.receive(q, 0.05), PacketStatus::kTimeout);
  EXPECT_EQ(rx.rejected(PacketStatus::kTruncated), 1u);
  EXPECT_EQ(rx.rejected(PacketStatus::kBadChecksum), 1u);
  EXPECT_EQ(rx.rejected(PacketStatus::kBadLength), 1u);
}

TEST(UdpBridge, BadAddressesThrowWithTheAddressNamed) {
  try {
    UdpSender tx("not-an-ip", 5005);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not-an-ip"), std::string::npos);
  }
  EXPECT_THROW(UdpSender("127.0.0.1", 70000), std::runtime_error);
}
