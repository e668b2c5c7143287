#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "lapfov/control/ur5.hpp"
#include "lapfov/robot/ur_realtime.hpp"

using namespace lapfov::robot;
using lapfov::core::Vec6;

namespace {
// A state message as a UR controller sends it: big-endian, fields at the documented offsets,
// everything else filled with a recognisable pattern so a wrong offset shows up.
std::vector<std::uint8_t> make_message(std::uint32_t length, double t, const Vec6& q,
                                       double robot_mode = 7, double safety_mode = 1) {
  std::vector<std::uint8_t> m(length, 0);
  for (std::size_t off = 4; off + 8 <= length; off += 8) write_be_f64(1000.0 + off, m.data() + off);
  write_be_u32(length, m.data());
  write_be_f64(t, m.data() + 4);
  for (int i = 0; i < 6; ++i) {
    write_be_f64(q(i), m.data() + 252 + 8 * i);
    write_be_f64(0.01 * (i + 1), m.data() + 300 + 8 * i);
    write_be_f64(0.1 * (i + 1), m.data() + 444 + 8 * i);
  }
  write_be_f64(robot_mode, m.data() + 756);
  write_be_f64(safety_mode, m.data() + 812);
  write_be_f64(0.75, m.data() + 940);
  if (length >= 1060) write_be_f64(2.0, m.data() + 1052);  // older layouts end earlier
  return m;
}

const Vec6 kQ(0.1, -1.3, 1.6, -1.9, -1.57, 0.2);

// A one-connection loopback TCP server standing in for the controller's port 30003.
struct FakeController {
  int listen_fd = -1, conn_fd = -1, port = 0;
  FakeController() {
    listen_fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    int one = 1;
    ::setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    EXPECT_EQ(::bind(listen_fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(listen_fd, 1), 0);
    socklen_t len = sizeof a;
    ::getsockname(listen_fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
  }
  ~FakeController() {
    if (conn_fd >= 0) ::close(conn_fd);
    ::close(listen_fd);
  }
  void accept_one() { conn_fd = ::accept(listen_fd, nullptr, nullptr); }
  void send(const std::vector<std::uint8_t>& m, std::size_t split = 0) {
    // Optionally in two pieces, as TCP may deliver it.
    if (split > 0 && split < m.size()) {
      ASSERT_EQ(::send(conn_fd, m.data(), split, 0), static_cast<ssize_t>(split));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      ASSERT_EQ(::send(conn_fd, m.data() + split, m.size() - split, 0),
                static_cast<ssize_t>(m.size() - split));
    } else {
      ASSERT_EQ(::send(conn_fd, m.data(), m.size(), 0), static_cast<ssize_t>(m.size()));
    }
  }
  std::string read_line(double timeout_s = 1.0) {
    std::string s;
    char c;
    pollfd p{conn_fd, POLLIN, 0};
    while (::poll(&p, 1, static_cast<int>(timeout_s * 1000)) > 0 &&
           ::recv(conn_fd, &c, 1, 0) == 1) {
      s.push_back(c);
      if (c == '\n') break;
    }
    return s;
  }
};

UrScriptOptions options_for(int port) {
  UrScriptOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.read_timeout_s = 0.2;
  return o;
}
}  // namespace

TEST(UrRealtime, ParsesEveryKnownMessageLength) {
  for (std::uint32_t len : {1060u, 1108u, 1116u, 1140u}) {
    const auto m = make_message(len, 123.456, kQ);
    UrRealtimeState s;
    ASSERT_EQ(parse_ur_realtime(m.data(), m.size(), s), UrParseStatus::kOk) << len;
    EXPECT_EQ(s.message_bytes, len);
    EXPECT_EQ(s.time_s, 123.456);
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(s.q_actual_rad(i), kQ(i));
      EXPECT_DOUBLE_EQ(s.qd_actual_radps(i), 0.01 * (i + 1));
      EXPECT_DOUBLE_EQ(s.tool_vector_actual(i), 0.1 * (i + 1));
    }
    EXPECT_EQ(s.robot_mode, 7.0);
    EXPECT_EQ(s.safety_mode, 1.0);
    EXPECT_EQ(s.speed_scaling, 0.75);
    EXPECT_EQ(s.program_state, 2.0);
  }
}

TEST(UrRealtime, RejectsOldVersionsTruncationDesyncAndNonFinite) {
  UrRealtimeState s;
  s.time_s = -1;
  const auto old = make_message(1044, 1.0, kQ);  // software 3.0-3.1 layout
  EXPECT_EQ(parse_ur_realtime(old.data(), old.size(), s), UrParseStatus::kTooShort);
  auto m = make_message(1116, 1.0, kQ);
  EXPECT_EQ(parse_ur_realtime(m.data(), 1000, s), UrParseStatus::kTruncated);
  EXPECT_EQ(parse_ur_realtime(m.data(), 3, s), UrParseStatus::kTruncated);
  write_be_u32(5000, m.data());
  EXPECT_EQ(parse_ur_realtime(m.data(), m.size(), s), UrParseStatus::kTooLong);
  auto n = make_message(1116, 1.0, kQ);
  write_be_f64(std::numeric_limits<double>::quiet_NaN(), n.data() + 252 + 8 * 3);
  EXPECT_EQ(parse_ur_realtime(n.data(), n.size(), s), UrParseStatus::kNonFinite);
  EXPECT_EQ(s.time_s, -1);  // untouched on failure
}

// Found by fuzz/fuzz_ur_state.cpp: a NaN program state was accepted. Each field the parser
// reads, NaN or infinite, rejects the message.
TEST(UrRealtime, EveryFieldReadNonFiniteIsRejected) {
  using O = UrRealtimeOffsets;
  std::vector<std::size_t> offsets = {O::kTime, O::kRobotMode, O::kSafetyMode, O::kSpeedScaling,
                                      O::kProgramState};
  for (std::size_t i = 0; i < 6; ++i)
    for (std::size_t base : {O::kQActual, O::kQdActual, O::kToolVectorActual})
      offsets.push_back(base + 8 * i);
  for (const std::size_t off : offsets) {
    for (const double bad :
         {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::infinity()}) {
      auto m = make_message(1116, 1.0, kQ);
      write_be_f64(bad, m.data() + off);
      UrRealtimeState s;
      EXPECT_EQ(parse_ur_realtime(m.data(), m.size(), s), UrParseStatus::kNonFinite) << off;
    }
  }
}

TEST(UrRealtime, BigEndianHelpersRoundTrip) {
  std::uint8_t b[8];
  write_be_f64(1.0, b);  // IEEE 754 1.0 = 0x3FF0000000000000
  EXPECT_EQ(b[0], 0x3F);
  EXPECT_EQ(b[1], 0xF0);
  EXPECT_EQ(read_be_f64(b), 1.0);
  write_be_u32(1116, b);
  EXPECT_EQ(b[2], 0x04);
  EXPECT_EQ(b[3], 0x5C);
  EXPECT_EQ(read_be_u32(b), 1116u);
}

TEST(UrRealtime, SpeedlLineIsValidUrScript) {
  char buf[256];
  Vec6 v;
  v << 0.01, -0.02, 0.003, 0.1, -0.2, 0.05;
  const std::size_t n = format_speedl(v, 0.5, 0.1, buf, sizeof buf);
  ASSERT_GT(n, 0u);
  EXPECT_EQ(std::string(buf, n),
            "speedl([0.010000,-0.020000,0.003000,0.100000,-0.200000,0.050000],0.5000,0.1000)\n");
  EXPECT_EQ(format_speedl(v, 0.5, 0.1, buf, 20), 0u);
}

TEST(UrScriptRobot, ReadsStatesAndStreamsSpeedlOverLoopback) {
  FakeController ctl;
  std::thread acceptor([&] { ctl.accept_one(); });
  UrScriptRobot robot(options_for(ctl.port));
  acceptor.join();
  ASSERT_GE(ctl.conn_fd, 0);

  ctl.send(make_message(1116, 10.0, kQ), 500);  // split across two TCP segments
  RobotState s;
  ASSERT_EQ(robot.read_state(s), BackendStatus::kOk);
  EXPECT_EQ(s.time_s, 10.0);
  EXPECT_EQ(s.q_rad, kQ);
  const lapfov::control::Ur5Model ur5;
  EXPECT_LT((s.T_base_ee - lapfov::control::ur5_forward(ur5, kQ)).norm(), 1e-12);
  EXPECT_EQ(s.speed_scaling, 0.75);
  // Two messages queued while the host was busy: control runs on the newest.
  ctl.send(make_message(1108, 10.008, kQ));
  ctl.send(make_message(1116, 10.016, kQ));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(robot.read_state(s), BackendStatus::kOk);
  EXPECT_EQ(s.time_s, 10.016);
  EXPECT_EQ(robot.skipped_messages(), 1u);

  Vec6 v;
  v << 0.01, 0, 0, 0, 0, -0.1;
  ASSERT_EQ(robot.command_twist(v), BackendStatus::kOk);
  EXPECT_EQ(ctl.read_line(),
            "speedl([0.010000,0.000000,0.000000,0.000000,0.000000,-0.100000],"
            "0.5000,0.1000)\n");
  Vec6 bad = v;
  bad(2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(robot.command_twist(bad), BackendStatus::kNonFinite);

  // Protective stop reported by the controller: commands are refused, not streamed.
  ctl.send(make_message(1116, 10.024, kQ, 7, 3));
  ASSERT_EQ(robot.read_state(s), BackendStatus::kOk);
  EXPECT_EQ(s.safety_mode, 3);
  EXPECT_EQ(robot.command_twist(v), BackendStatus::kNotRunning);

  robot.stop();
  EXPECT_EQ(ctl.read_line(), "stopl(0.5000)\n");

  // Silence: the read times out instead of blocking the control loop.
  EXPECT_EQ(robot.read_state(s), BackendStatus::kTimeout);
  // An unsupported (pre-3.2) message cannot be framed: the link is dropped.
  ctl.send(make_message(1044, 11.0, kQ));
  EXPECT_EQ(robot.read_state(s), BackendStatus::kProtocolError);
  EXPECT_EQ(robot.rejected_messages(), 1u);
  EXPECT_EQ(robot.read_state(s), BackendStatus::kDisconnected);
  EXPECT_EQ(robot.command_twist(v), BackendStatus::kDisconnected);
}

TEST(UrScriptRobot, PeerClosingIsReportedAsDisconnected) {
  FakeController ctl;
  std::thread acceptor([&] { ctl.accept_one(); });
  UrScriptRobot robot(options_for(ctl.port));
  acceptor.join();
  auto m = make_message(1116, 1.0, kQ);
  m.resize(600);  // half a message, then the controller goes away
  ctl.send(m);
  ::close(ctl.conn_fd);
  ctl.conn_fd = -1;
  RobotState s;
  EXPECT_EQ(robot.read_state(s), BackendStatus::kDisconnected);
}

TEST(UrScriptRobot, ConnectFailureThrowsWithTheAddress) {
  int port;
  {
    FakeController closed;  // grab a free port, then close it
    port = closed.port;
  }
  try {
    UrScriptRobot robot(options_for(port));
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(port)), std::string::npos)
        << e.what();
  }
  UrScriptOptions bad = options_for(30003);
  bad.speedl_time_s = 2.0;
  EXPECT_THROW(UrScriptRobot{bad}, std::invalid_argument);
}

// A host loop's options: the read timeout follows the period (4 of them, at least 0.1 s), the
// stop deceleration is the one given, the rest are the defaults; the result validates.
TEST(UrScriptOptions, ForLoopFollowsThePeriod) {
  const UrScriptOptions fast = UrScriptOptions::for_loop("10.0.0.2", 30013, 0.008, 0.1, 0.7, {});
  EXPECT_EQ(fast.host, "10.0.0.2");
  EXPECT_EQ(fast.port, 30013);
  EXPECT_DOUBLE_EQ(fast.period_s, 0.008);
  EXPECT_DOUBLE_EQ(fast.read_timeout_s, 0.1);  // 4 periods are 32 ms: the floor
  EXPECT_DOUBLE_EQ(fast.speedl_time_s, 0.1);
  EXPECT_DOUBLE_EQ(fast.stop_accel_mps2, 0.7);
  EXPECT_DOUBLE_EQ(fast.speedl_accel_mps2, UrScriptOptions{}.speedl_accel_mps2);
  EXPECT_NO_THROW(fast.validate());
  const UrScriptOptions slow = UrScriptOptions::for_loop("10.0.0.2", 30013, 0.05, 0.2, 0.7, {});
  EXPECT_DOUBLE_EQ(slow.read_timeout_s, 0.2);
  EXPECT_THROW(UrScriptOptions::for_loop("", 30013, 0.008, 0.1, 0.7, {}).validate(),
               std::invalid_argument);
}
