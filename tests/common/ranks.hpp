#pragma once
// Data-parallel launches for the trainers' tests: N copies of a command as the ranks of one run,
// with torchrun's variables on a free loopback port, each rank's output in its own log.
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace lapfov::testing {

/// A TCP port that was free a moment ago (bound to port 0 and released).
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    throw std::runtime_error("free_port: no loopback port");
  ::close(fd);
  return ntohs(a.sin_port);
}

/// One rank's process: `sh -c "exec <command>"` with its output in `log`.
struct RankProcess {
  pid_t pid = -1;
  std::filesystem::path log;
  std::string output() const {
    std::ifstream in(log);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  /// The exit code (128 + the signal if one killed it).
  int wait() const {
    int st = 0;
    if (::waitpid(pid, &st, 0) != pid) return -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
};

/// Starts `world` ranks of `command` (RANK=0..world-1, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR
/// 127.0.0.1, MASTER_PORT `port`), rank r's output in `<log_prefix><r>.log`.
inline std::vector<RankProcess> start_ranks(int world, const std::string& command, int port,
                                            const std::filesystem::path& log_prefix) {
  std::vector<RankProcess> ranks;
  for (int r = 0; r < world; ++r) {
    RankProcess p;
    p.log = log_prefix.string() + std::to_string(r) + ".log";
    const std::string line = "RANK=" + std::to_string(r) + " LOCAL_RANK=" + std::to_string(r) +
                             " WORLD_SIZE=" + std::to_string(world) +
                             " MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) +
                             " exec " + command + " >'" + p.log.string() + "' 2>&1";
    const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
    if (::posix_spawn(&p.pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0)
      throw std::runtime_error("start_ranks: cannot spawn /bin/sh");
    ranks.push_back(p);
  }
  return ranks;
}

/// Waits for every rank: "" when each exited 0, else each failed rank's exit code and output.
inline std::string wait_all(const std::vector<RankProcess>& ranks) {
  std::string failed;
  for (std::size_t r = 0; r < ranks.size(); ++r) {
    const int code = ranks[r].wait();
    if (code != 0)
      failed += "rank " + std::to_string(r) + " exited " + std::to_string(code) + ":\n" +
                ranks[r].output() + "\n";
  }
  return failed;
}

/// Waits until `p`'s log contains `needle` (true) or `timeout_s` passes (false).
inline bool wait_for_output(const RankProcess& p, const std::string& needle, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (p.output().find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

}  // namespace lapfov::testing
