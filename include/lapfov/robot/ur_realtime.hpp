#pragma once
// UR real-time client interface (TCP port 30003, CB3 and e-series controllers; SPEC §9 backend
// `urscript`): state messages in, URScript `speedl` lines out on the same socket.
//
// State message (big-endian, as the controller sends it at 125 Hz on CB3 / 500 Hz on e-series):
// an int32 total length (including itself) followed by float64 fields. Byte offsets of the fields
// this parser reads (UR "client interface" field list, unchanged since software 3.2):
//
//   offset  field                          offset  field
//        0  int32 message size                  444  Tool vector actual (x y z rx ry rz)
//        4  Time [s]                            756  Robot mode
//      252  q actual [rad] x6                   812  Safety mode
//      300  qd actual [rad/s] x6                940  Speed scaling
//                                              1052  Program state (last field read; ends 1060)
//
// Version/length check: the message must be at least kMinMessageBytes = 1060 long (all fields
// above present; software >= 3.2: 1060 on 3.2-3.4, 1108 on 3.5-3.9, 1116 on 3.10+ and 5.x, longer
// on newer e-series, which only append fields) and at most kMaxMessageBytes = 4096 (a framing
// guard: anything longer means the stream is out of sync). Shorter messages (1044 and below,
// software 1.x-3.1) are rejected as kTooShort: their layout differs.
//
// \code
//   UrRealtimeState s;
//   UrParseStatus st = parse_ur_realtime(buf, n, s);   // n = the message's own length
//   UrScriptRobot robot(UrScriptOptions{"192.168.1.10"});  // connects to port 30003
//   robot.read_state(state); robot.command_twist(twist);   // "speedl([...], a, t)\n"
// \endcode
#include <cstddef>
#include <cstdint>
#include <string>

#include "lapfov/control/ur5.hpp"
#include "lapfov/robot/backend.hpp"

namespace lapfov::robot {

inline constexpr std::size_t kUrMinMessageBytes = 1060;
inline constexpr std::size_t kUrMaxMessageBytes = 4096;

/// Byte offsets in the real-time state message (see the table above).
struct UrRealtimeOffsets {
  static constexpr std::size_t kTime = 4;
  static constexpr std::size_t kQActual = 252;
  static constexpr std::size_t kQdActual = 300;
  static constexpr std::size_t kToolVectorActual = 444;
  static constexpr std::size_t kRobotMode = 756;
  static constexpr std::size_t kSafetyMode = 812;
  static constexpr std::size_t kSpeedScaling = 940;
  static constexpr std::size_t kProgramState = 1052;
};

struct UrRealtimeState {
  std::uint32_t message_bytes = 0;
  double time_s = 0.0;
  Vec6 q_actual_rad = Vec6::Zero();
  Vec6 qd_actual_radps = Vec6::Zero();
  Vec6 tool_vector_actual = Vec6::Zero();  ///< TCP pose: position [m], rotation vector [rad]
  double robot_mode = 0.0;                 ///< 7 = RUNNING
  double safety_mode = 0.0;                ///< 1 = NORMAL
  double speed_scaling = 0.0;
  double program_state = 0.0;
};

enum class UrParseStatus : std::uint8_t {
  kOk,
  kTruncated,  ///< fewer bytes than the message's own length field says
  kTooShort,   ///< length field below kUrMinMessageBytes (unsupported software version)
  kTooLong,    ///< length field above kUrMaxMessageBytes (stream out of sync)
  kNonFinite,  ///< a field read is NaN/Inf
};
const char* to_string(UrParseStatus s) noexcept;

/// Big-endian helpers (exposed for tests and packet builders).
double read_be_f64(const std::uint8_t* p) noexcept;
std::uint32_t read_be_u32(const std::uint8_t* p) noexcept;
void write_be_f64(double v, std::uint8_t* p) noexcept;
void write_be_u32(std::uint32_t v, std::uint8_t* p) noexcept;

/// Parses one message of `size` bytes starting at `data` (its first 4 bytes are the length).
UrParseStatus parse_ur_realtime(const std::uint8_t* data, std::size_t size,
                                UrRealtimeState& out) noexcept;

/// Formats the URScript line `speedl([vx,vy,vz,wx,wy,wz],a,t)\n` into `buf` (no allocation).
/// Returns the number of characters written, or 0 if `cap` is too small.
std::size_t format_speedl(const Vec6& twist_base_ee, double accel_mps2, double time_s, char* buf,
                          std::size_t cap) noexcept;

struct UrScriptOptions {
  std::string host = "127.0.0.1";  ///< controller address (IPv4 dotted quad)
  int port = 30003;                ///< real-time interface
  double connect_timeout_s = 2.0;  ///< [s]
  double read_timeout_s = 0.1;     ///< state read timeout [s]; > several periods
  double period_s = 0.008;         ///< nominal state period [s] (125 Hz CB3; 0.002 e-series)
  /// speedl acceleration a [m/s^2] (also the rotational one): the controller ramps to the new
  /// twist with it; the safety limiter has already limited the acceleration, so this may be high.
  double speedl_accel_mps2 = 0.5;
  /// speedl t [s]: the controller keeps the twist this long, then decelerates to rest. Acts as
  /// the host-silence watchdog (range [2 periods, 0.5 s]).
  double speedl_time_s = 0.1;
  double stop_accel_mps2 = 0.5;  ///< stopl deceleration [m/s^2]
  control::Ur5Model ur5;         ///< DH model: T_base_ee = forward(q_actual)
  void validate() const;

  /// The options of a host control loop at `period_s` (deploy's, record_sequence's): the state
  /// read times out after 4 periods (at least 0.1 s), stopl decelerates at `stop_accel_mps2`
  /// (the safety limiter's linear acceleration limit); the other fields keep their defaults.
  static UrScriptOptions for_loop(const std::string& host, int port, double period_s,
                                  double speedl_time_s, double stop_accel_mps2,
                                  const control::Ur5Model& ur5);
};

/// UR real-time interface client. The state stream paces the control loop (read_state blocks
/// for the next message; if several are queued it returns the newest). T_base_ee comes from
/// q_actual through the DH model (so it is the flange whatever TCP is configured on the pendant;
/// speedl moves the configured TCP, so the TCP must be set to zero for the twist to be the flange's
/// — see docs/deploy.md).
class UrScriptRobot final : public RobotBackend {
 public:
  /// Connects (throws std::runtime_error naming host:port on failure).
  explicit UrScriptRobot(const UrScriptOptions& options);
  ~UrScriptRobot() override;
  UrScriptRobot(const UrScriptRobot&) = delete;
  UrScriptRobot& operator=(const UrScriptRobot&) = delete;

  const char* name() const noexcept override { return "urscript"; }
  BackendStatus read_state(RobotState& state) noexcept override;
  BackendStatus command_twist(const Vec6& twist_base_ee) noexcept override;
  void stop() noexcept override;
  bool paces_itself() const noexcept override { return true; }
  double period_s() const noexcept override { return options_.period_s; }

  const UrRealtimeState& last_message() const noexcept { return last_; }
  /// Messages dropped for failing the length/version check.
  std::uint64_t rejected_messages() const noexcept { return rejected_; }
  /// Valid messages skipped because a newer one was already waiting (latest-state policy).
  std::uint64_t skipped_messages() const noexcept { return skipped_; }

 private:
  BackendStatus read_one(double timeout_s) noexcept;
  bool recv_exact(std::uint8_t* dst, std::size_t n, double timeout_s) noexcept;
  bool send_all(const char* data, std::size_t n) noexcept;

  UrScriptOptions options_;
  int fd_ = -1;
  UrRealtimeState last_;
  std::uint64_t rejected_ = 0;
  std::uint64_t skipped_ = 0;
  std::uint8_t buf_[kUrMaxMessageBytes]{};
};

}  // namespace lapfov::robot
