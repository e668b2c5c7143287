// libFuzzer target: robot::parse_ur_realtime, the UR real-time state message, on arbitrary bytes
// (the parser is handed the bytes received, `size` of them). An accepted message lies within the
// bytes given and the length bounds, and every field read is finite.
#include <cmath>

#include "fuzz_input.hpp"
#include "lapfov/robot/ur_realtime.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using lapfov::fuzz::require;
  namespace robot = lapfov::robot;
  robot::UrRealtimeState s;
  if (!lapfov::fuzz::accepted(robot::parse_ur_realtime, data, size, s)) return 0;
  require(s.message_bytes >= robot::kUrMinMessageBytes &&
              s.message_bytes <= robot::kUrMaxMessageBytes && s.message_bytes <= size,
          "accepted length within bounds and within the bytes given");
  require(s.message_bytes == robot::read_be_u32(data), "length = the length field");
  require(std::isfinite(s.time_s) && s.q_actual_rad.allFinite() && s.qd_actual_radps.allFinite() &&
              s.tool_vector_actual.allFinite() && std::isfinite(s.robot_mode) &&
              std::isfinite(s.safety_mode) && std::isfinite(s.speed_scaling) &&
              std::isfinite(s.program_state),
          "fields finite");
  return 0;
}
