// libFuzzer target: robot::decode_tip_packet, the UDP tip datagram, on arbitrary bytes. An
// accepted datagram re-encodes to exactly the bytes received (fixed layout, checksummed), so
// nothing was read from outside it and nothing was altered.
#include <cmath>
#include <cstring>

#include "fuzz_input.hpp"
#include "lapfov/robot/udp_bridge.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using lapfov::fuzz::require;
  namespace robot = lapfov::robot;
  robot::TipPacket p;
  if (!lapfov::fuzz::accepted(robot::decode_tip_packet, data, size, p)) return 0;
  require(size == robot::kTipPacketBytes, "accepted size");
  const robot::TipPacketBytes again = robot::encode_tip_packet(p);
  require(std::memcmp(again.data(), data, again.size()) == 0, "decode then encode is identity");
  require(std::isfinite(p.stamp_s) && std::isfinite(p.tip_u_px) && std::isfinite(p.tip_v_px) &&
              std::isfinite(p.tip_depth_m) && std::isfinite(p.target_u_px) &&
              std::isfinite(p.target_v_px) && std::isfinite(p.target_depth_m),
          "fields finite");
  return 0;
}
