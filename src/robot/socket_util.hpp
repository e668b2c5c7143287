#pragma once
// Small POSIX socket helpers shared by the UR client and the UDP bridge (private to src/robot).
#include <netinet/in.h>

#include <string>

namespace lapfov::robot::detail {

/// Fills `addr` for an IPv4 dotted-quad `host` and `port`; throws std::runtime_error otherwise.
sockaddr_in make_ipv4(const std::string& host, int port);

/// poll() for readability; true if readable within timeout_s.
bool wait_readable(int fd, double timeout_s) noexcept;

}  // namespace lapfov::robot::detail
