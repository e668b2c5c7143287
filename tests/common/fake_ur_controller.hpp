#pragma once
// A stand-in for a UR controller's real-time port on loopback, for the tests that run `deploy
// --backend urscript`: a SimRobot that streams 1116-byte real-time state messages every 8 ms
// (125 Hz) and executes the speedl lines it receives (speedl's t = 0.1 s: a silent host's twist
// runs out), and records stopl. One connection; stop() (or the destructor) ends it.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/robot/ur_realtime.hpp"

namespace lapfov::testing {

class FakeUrController {
 public:
  FakeUrController() {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
          ::listen(listen_fd_, 1) == 0;
    socklen_t alen = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &alen);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~FakeUrController() { stop(); }
  FakeUrController(const FakeUrController&) = delete;
  FakeUrController& operator=(const FakeUrController&) = delete;

  bool listening() const { return ok_; }
  int port() const { return port_; }
  void stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
  }
  long speedl_lines() const { return speedl_lines_; }
  bool got_stop() const { return got_stop_; }
  double stop_time_s() const { return stop_time_s_; }  ///< controller time of the first stopl
  /// Controller time of the first speedl line: when the client's loop began (< 0: none yet).
  double first_speedl_time_s() const { return first_speedl_time_s_; }
  double time_s() const { return time_s_; }  ///< the controller's clock [s]
  bool connected() const { return connected_; }

 private:
  void serve() {
    pollfd p{listen_fd_, POLLIN, 0};
    for (int waited = 0; !done_ && ::poll(&p, 1, 100) != 1; ++waited)
      if (waited > 600) return;  // nobody connected within a minute
    if (done_) return;
    const int fd = ::accept(listen_fd_, nullptr, nullptr);
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL, 0) | O_NONBLOCK);
    connected_ = true;
    robot::SimRobotOptions so;
    so.q0_rad = core::Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
    robot::SimRobot robot(so);
    std::vector<std::uint8_t> msg(1116, 0);
    std::string in;
    core::Vec6 twist = core::Vec6::Zero();
    double t_cmd = -1.0;
    auto next = std::chrono::steady_clock::now();
    while (!done_) {
      robot::RobotState st;
      robot.read_state(st);
      time_s_ = st.time_s;
      robot::write_be_u32(1116, msg.data());
      robot::write_be_f64(st.time_s, msg.data() + 4);
      for (int i = 0; i < 6; ++i) {
        robot::write_be_f64(st.q_rad(i), msg.data() + 252 + 8 * i);
        robot::write_be_f64(st.qd_radps(i), msg.data() + 300 + 8 * i);
      }
      robot::write_be_f64(7, msg.data() + 756);  // RUNNING
      robot::write_be_f64(1, msg.data() + 812);  // NORMAL
      robot::write_be_f64(1, msg.data() + 940);  // speed scaling
      if (::send(fd, msg.data(), msg.size(), MSG_NOSIGNAL) < 0) break;
      char buf[4096];
      ssize_t n;
      while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) in.append(buf, static_cast<size_t>(n));
      if (n == 0) break;  // the client closed
      for (size_t nl; (nl = in.find('\n')) != std::string::npos; in.erase(0, nl + 1)) {
        const std::string line = in.substr(0, nl);
        double v[6], acc, t;
        if (std::sscanf(line.c_str(), "speedl([%lf,%lf,%lf,%lf,%lf,%lf],%lf,%lf)", &v[0], &v[1],
                        &v[2], &v[3], &v[4], &v[5], &acc, &t) == 8) {
          for (int i = 0; i < 6; ++i) twist(i) = v[i];
          t_cmd = st.time_s;
          if (speedl_lines_ == 0) first_speedl_time_s_ = st.time_s;
          ++speedl_lines_;
        } else if (line.rfind("stopl(", 0) == 0) {
          if (!got_stop_) stop_time_s_ = st.time_s;
          got_stop_ = true;
          twist.setZero();
        }
      }
      if (st.time_s - t_cmd > 0.1) twist.setZero();  // speedl's t ran out
      robot.command_twist(twist);
      next += std::chrono::milliseconds(8);
      std::this_thread::sleep_until(next);
    }
    ::close(fd);
  }

  int listen_fd_ = -1, port_ = 0;
  bool ok_ = false;
  std::thread thread_;
  std::atomic<bool> done_{false}, got_stop_{false}, connected_{false};
  std::atomic<long> speedl_lines_{0};
  std::atomic<double> time_s_{0.0}, stop_time_s_{-1.0}, first_speedl_time_s_{-1.0};
};

}  // namespace lapfov::testing
