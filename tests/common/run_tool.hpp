#pragma once
// Runs a command line through the shell the way a user would, for the executables' tests: its
// exit code (128 + the signal if one killed it) and what it printed; and a folder per test (as a
// path, or as a fixture).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/scratch.hpp"

namespace lapfov::testing {

/// Runs `f` when it goes out of scope: a listener thread stopped and joined however the block
/// that ran the tool is left.
template <typename F>
class ScopeExit {
 public:
  explicit ScopeExit(F f) : f_(std::move(f)) {}
  ~ScopeExit() { f_(); }
  ScopeExit(const ScopeExit&) = delete;
  ScopeExit& operator=(const ScopeExit&) = delete;

 private:
  F f_;
};

struct ToolRun {
  int code = -1;
  std::string output;  ///< what the command wrote to the captured stream(s)
};

enum class Capture { kStderr, kStdoutAndStderr };

/// Runs `command` (`sh -c`), its output redirected into `log` (overwritten; pick a per-process
/// path), and returns the exit code and that output.
inline ToolRun run_command(const std::string& command, const std::filesystem::path& log,
                           Capture capture = Capture::kStderr) {
  const std::string redirect = capture == Capture::kStderr ? " >/dev/null 2>'" + log.string() + "'"
                                                           : " >'" + log.string() + "' 2>&1";
  const int st = std::system((command + redirect).c_str());
  ToolRun r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  std::ifstream in(log);
  r.output.assign(std::istreambuf_iterator<char>(in), {});
  return r;
}

/// A fresh folder for the running test, `<prefix><test name>` in the process's scratch folder
/// (process_temp_dir: ctest runs test cases as parallel processes, so each has its own); an old
/// one is emptied.
inline std::filesystem::path per_test_dir(const std::string& prefix) {
  const std::filesystem::path dir =
      lapfov::testing::process_temp_dir() /
      (prefix + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// A test fixture whose every test gets a fresh per_test_dir(prefix) as `dir_`, holding the
/// (empty) `subfolders`, removed after it; p(name) is a path in it. A derived fixture's SetUp
/// calls DirTest::SetUp() first.
class DirTest : public ::testing::Test {
 protected:
  explicit DirTest(std::string prefix, std::vector<std::string> subfolders = {})
      : prefix_(std::move(prefix)), subfolders_(std::move(subfolders)) {}
  void SetUp() override {
    dir_ = per_test_dir(prefix_);
    for (const std::string& sub : subfolders_) std::filesystem::create_directories(dir_ / sub);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string p(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;

 private:
  std::string prefix_;
  std::vector<std::string> subfolders_;
};

/// `LAPFOV_BIN_DIR/<tool_and_args>`: an executable of this build.
inline std::string bin(const std::string& tool_and_args) {
  return std::string(LAPFOV_BIN_DIR) + "/" + tool_and_args;
}

}  // namespace lapfov::testing
