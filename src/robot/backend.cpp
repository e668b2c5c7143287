#include "lapfov/robot/backend.hpp"

#include <algorithm>
#include <chrono>
#include <thread>

#include "lapfov/core/enum_names.hpp"

namespace lapfov::robot {

namespace {
constexpr const char* kBackendStatusNames[] = {
    "ok", "timeout", "disconnected", "protocol_error", "not_running", "joint_limit", "non_finite"};
}  // namespace

const char* to_string(BackendStatus s) noexcept {
  return core::enum_name(s, kBackendStatusNames);
}

BackendStatus read_first_state(RobotBackend& backend, RobotState& state, double timeout_s) {
  using clock = std::chrono::steady_clock;
  const clock::time_point deadline =
      clock::now() + std::chrono::duration_cast<clock::duration>(
                         std::chrono::duration<double>(std::max(0.0, timeout_s)));
  for (;;) {
    const BackendStatus st = backend.read_state(state);
    if (st != BackendStatus::kTimeout || clock::now() >= deadline) return st;
    if (!backend.paces_itself())  // a pacing backend's read already waited for its stream
      std::this_thread::sleep_for(std::chrono::duration<double>(backend.period_s()));
  }
}

}  // namespace lapfov::robot
