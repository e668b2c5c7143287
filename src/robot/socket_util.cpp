#include "socket_util.hpp"

#include <arpa/inet.h>
#include <poll.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace lapfov::robot::detail {

sockaddr_in make_ipv4(const std::string& host, int port) {
  if (port < 0 || port > 65535)
    throw std::runtime_error("port " + std::to_string(port) + " outside [0, 65535]");
  sockaddr_in a;
  std::memset(&a, 0, sizeof a);
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw std::runtime_error("'" + host + "' is not an IPv4 address (dotted quad expected)");
  return a;
}

bool wait_readable(int fd, double timeout_s) noexcept {
  pollfd p{fd, POLLIN, 0};
  const int ms = timeout_s <= 0 ? 0 : static_cast<int>(std::ceil(timeout_s * 1e3));
  const int r = ::poll(&p, 1, ms);
  return r > 0 && (p.revents & (POLLIN | POLLHUP | POLLERR));
}

}  // namespace lapfov::robot::detail
