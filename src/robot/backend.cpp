#include "lapfov/robot/backend.hpp"

#include "lapfov/core/enum_names.hpp"

namespace lapfov::robot {

namespace {
constexpr const char* kBackendStatusNames[] = {
    "ok", "timeout", "disconnected", "protocol_error", "not_running", "joint_limit", "non_finite"};
}  // namespace

const char* to_string(BackendStatus s) noexcept {
  return core::enum_name(s, kBackendStatusNames);
}

}  // namespace lapfov::robot
