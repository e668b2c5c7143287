// robot::read_first_state: the first state of a run, waited for while the backend has none yet.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "lapfov/robot/backend.hpp"

using namespace lapfov;

namespace {

// A backend that answers each read_state with the next status of a script (its last one from
// then on), counting the reads.
class ScriptedBackend final : public robot::RobotBackend {
 public:
  ScriptedBackend(std::vector<robot::BackendStatus> script, bool paces)
      : script_(std::move(script)), paces_(paces) {}
  const char* name() const noexcept override { return "scripted"; }
  robot::BackendStatus read_state(robot::RobotState& s) noexcept override {
    const robot::BackendStatus st = script_[std::min(reads_, script_.size() - 1)];
    ++reads_;
    if (st == robot::BackendStatus::kOk) s.time_s = static_cast<double>(reads_);
    return st;
  }
  robot::BackendStatus command_twist(const core::Vec6&) noexcept override {
    return robot::BackendStatus::kOk;
  }
  void stop() noexcept override {}
  bool paces_itself() const noexcept override { return paces_; }
  double period_s() const noexcept override { return 0.001; }
  std::size_t reads() const { return reads_; }

 private:
  std::vector<robot::BackendStatus> script_;
  bool paces_;
  std::size_t reads_ = 0;
};

constexpr auto kTimeout = robot::BackendStatus::kTimeout;
constexpr auto kOk = robot::BackendStatus::kOk;

}  // namespace

// A backend late with its first state (a pose publisher behind on a loaded machine) is waited
// for: the state it then gives is the one returned.
TEST(ReadFirstState, WaitsForABackendWithNoStateYet) {
  for (const bool paces : {false, true}) {
    ScriptedBackend arm({kTimeout, kTimeout, kTimeout, kOk}, paces);
    robot::RobotState s;
    EXPECT_EQ(robot::read_first_state(arm, s, 60.0), kOk);
    EXPECT_EQ(arm.reads(), 4u);
    EXPECT_EQ(s.time_s, 4.0);
  }
}

// No state by the timeout: the timeout is the answer, after more than one try.
TEST(ReadFirstState, GivesUpWithTimeoutWhenNoStateComes) {
  ScriptedBackend arm({kTimeout}, false);
  robot::RobotState s;
  EXPECT_EQ(robot::read_first_state(arm, s, 0.02), kTimeout);
  EXPECT_GT(arm.reads(), 1u);
}

// Any other status is final: it is returned on the first read, without waiting.
TEST(ReadFirstState, ReturnsAnyOtherStatusAtOnce) {
  for (const auto st : {robot::BackendStatus::kDisconnected, robot::BackendStatus::kProtocolError,
                        robot::BackendStatus::kNotRunning}) {
    ScriptedBackend arm({st, kOk}, false);
    robot::RobotState s;
    EXPECT_EQ(robot::read_first_state(arm, s, 60.0), st) << robot::to_string(st);
    EXPECT_EQ(arm.reads(), 1u);
  }
  ScriptedBackend ready({kOk}, false);
  robot::RobotState s;
  EXPECT_EQ(robot::read_first_state(ready, s, 0.0), kOk);
  EXPECT_EQ(ready.reads(), 1u);
}
