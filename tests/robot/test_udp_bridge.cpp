#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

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
