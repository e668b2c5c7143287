#include "lapfov/robot/backend.hpp"

namespace lapfov::robot {

const char* to_string(BackendStatus s) noexcept {
  switch (s) {
    case BackendStatus::kOk:
      return "ok";
    case BackendStatus::kTimeout:
      return "timeout";
    case BackendStatus::kDisconnected:
      return "disconnected";
    case BackendStatus::kProtocolError:
      return "protocol_error";
    case BackendStatus::kNotRunning:
      return "not_running";
    case BackendStatus::kJointLimit:
      return "joint_limit";
    case BackendStatus::kNonFinite:
      return "non_finite";
  }
  return "?";
}

}  // namespace lapfov::robot
