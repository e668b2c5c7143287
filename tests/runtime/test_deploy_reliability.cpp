// deploy and servo_sim as processes: the hard safety ceilings refused on the command line (and
// the explicit override), SIGTERM during a run against a fake UR controller (a controlled stop,
// stopl, the log of every tick, the report, exit 143), SIGKILL (the streamed log on disk lacks
// at most the last second), and SIGINT on the simulated arm (exit 130).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/fake_ur_controller.hpp"
#include "common/run_tool.hpp"
#include "lapfov/runtime/run_log.hpp"

namespace fs = std::filesystem;

namespace {

fs::path out_dir(const std::string& name) {
  const fs::path p = lapfov::testing::process_temp_dir() / ("lapfov_test_reliability_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A child process running `args` (a shell word list) of the build's `tool`, its stdout and stderr
// in `log`; `exec` makes the pid the tool's own, so signals reach it.
pid_t spawn(const std::string& tool, const std::string& args, const fs::path& log) {
  const std::string cmd = "exec " + std::string(LAPFOV_BIN_DIR) + "/" + tool + " " + args + " > '" +
                          log.string() + "' 2>&1";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

struct Exit {
  int code = -1;   // exit status, or -1 when a signal ended it
  int signal = 0;  // the signal that ended it
  std::string output;
};

Exit wait_for(pid_t pid, const fs::path& log) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  Exit e;
  if (WIFEXITED(st)) e.code = WEXITSTATUS(st);
  if (WIFSIGNALED(st)) e.signal = WTERMSIG(st);
  std::ifstream in(log);
  e.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return e;
}

// A tool run to its end (no signal sent): the shared runner.
lapfov::testing::ToolRun run_tool(const std::string& tool, const std::string& args,
                                  const std::string& name) {
  using namespace lapfov::testing;
  return run_command(bin(tool + " " + args), out_dir(name) / "output.txt",
                     Capture::kStdoutAndStderr);
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// The complete rows of a CSV (a killed writer may leave a partial last line), as numbers.
struct Csv {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  int col(const std::string& name) const {
    for (std::size_t i = 0; i < columns.size(); ++i)
      if (columns[i] == name) return static_cast<int>(i);
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};
Csv read_csv(const fs::path& path) {
  Csv c;
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream all(text.substr(0, text.rfind('\n') + 1));
  std::string line, cell;
  if (!std::getline(all, line)) return c;
  std::istringstream h(line);
  while (std::getline(h, cell, ',')) c.columns.push_back(cell);
  while (std::getline(all, line)) {
    std::vector<double> row;
    std::istringstream r(line);
    while (std::getline(r, cell, ',')) row.push_back(std::stod(cell));
    if (row.size() == c.columns.size()) c.rows.push_back(row);
  }
  return c;
}

// The ticks' robot times: strictly increasing over the ticks that had a state from the robot; a
// tick without one (a read timeout when the machine is loaded) carries the last time + a period,
// an estimate that the next real state may equal.
void expect_in_time_order(const Csv& log) {
  const int t = log.col("time"), bs = log.col("backend_status");
  double last = -1e9;
  for (std::size_t i = 0; i < log.rows.size(); ++i) {
    ASSERT_GE(log.rows[i][t], last) << "row " << i;
    if (log.rows[i][bs] == 0.0) {
      ASSERT_GT(log.rows[i][t], last) << "row " << i;
      last = log.rows[i][t];
    }
  }
}

// Waits until the run has gone `t_s` s on the controller's clock from its first command (its
// start-up before that, from the connection on, takes longer on a loaded machine); false if the
// child ended or a minute passed first.
bool wait_for_run_time(const lapfov::testing::FakeUrController& ctl, pid_t pid, double t_s) {
  for (int i = 0; i < 6000; ++i) {
    const double t0 = ctl.first_speedl_time_s();
    if (t0 >= 0.0 && ctl.time_s() >= t0 + t_s) return true;
    int st = 0;
    if (::waitpid(pid, &st, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// What a deploy run against the fake UR controller did when signalled.
struct SignalledRun {
  fs::path dir;                  ///< its --out folder
  double t_signal = NAN;         ///< the controller's clock when the signal went
  double t_first_command = NAN;  ///< ... when the run's first speedl arrived
  Exit exit;
  bool got_stop = false;     ///< stopl reached the controller
  double stop_time_s = NAN;  ///< the controller's clock at the stopl
};

// A 20 s deploy run (urscript backend, into out_dir(name)) against a fake UR controller,
// signalled with `sig` `at_s` s of the controller's clock after the run's first command; a
// fatal failure when it never got there.
void signal_ur_run(const std::string& name, double at_s, int sig, SignalledRun& run) {
  lapfov::testing::FakeUrController ctl;
  ASSERT_TRUE(ctl.listening()) << "the fake UR controller does not listen";
  run.dir = out_dir(name);
  const pid_t pid = spawn("deploy",
                          "--quiet --backend urscript --perception gt --motion static "
                          "--duration 20 --ur-port " +
                              std::to_string(ctl.port()) + " --out " + run.dir.string(),
                          run.dir / "output.txt");
  run.t_signal = wait_for_run_time(ctl, pid, at_s) ? ctl.time_s() : NAN;
  run.t_first_command = ctl.first_speedl_time_s();
  ::kill(pid, sig);
  run.exit = wait_for(pid, run.dir / "output.txt");
  ctl.stop();
  run.got_stop = ctl.got_stop();
  run.stop_time_s = ctl.stop_time_s();
  ASSERT_TRUE(std::isfinite(run.t_signal))
      << "deploy did not run " << at_s << " s: " << run.exit.output;
}

}  // namespace

TEST(HardCeilings, EachLimitBeyondItsCeilingIsRefusedNamingFlagValueAndCeiling) {
  struct Case {
    const char* flag;
    const char* value;
    const char* ceiling;
  };
  const Case cases[] = {{"--max-linear-speed", "5", "0.25"}, {"--max-angular-speed", "2", "1"},
                        {"--max-linear-accel", "3", "1"},    {"--max-angular-accel", "10", "4"},
                        {"--max-rcm-error", "0.05", "0.01"}, {"--stale-after", "100", "1"}};
  // Every flag on servo_sim; deploy shares the check (ServoOptions::validate), so two there.
  auto refused = [&](const char* tool, const Case& c) {
    const auto e = run_tool(tool, std::string(c.flag) + " " + c.value, "refuse");
    EXPECT_EQ(e.code, 2) << tool << " " << c.flag << ": " << e.output;
    EXPECT_EQ(lines(e.output), 1) << e.output;
    // "--max-linear-speed 5 m/s is beyond the hard ceiling 0.25 m/s ..."
    EXPECT_NE(e.output.find(std::string(c.flag) + " " + c.value + " "), std::string::npos)
        << e.output;
    EXPECT_NE(e.output.find(std::string("hard ceiling ") + c.ceiling + " "), std::string::npos)
        << e.output;
    EXPECT_NE(e.output.find("--allow-unsafe-limits"), std::string::npos) << e.output;
  };
  for (const Case& c : cases) refused("servo_sim", c);
  refused("deploy", cases[0]);
  refused("deploy", cases[5]);
}

TEST(HardCeilings, AllowUnsafeLimitsAcceptsThem) {
  const fs::path d1 = out_dir("unsafe_servo_sim"), d2 = out_dir("unsafe_deploy");
  auto e = run_tool("servo_sim",
                    "--quiet --max-linear-speed 0.5 --stale-after 2 --allow-unsafe-limits "
                    "--duration 0.2 --out " +
                        d1.string(),
                    "unsafe1");
  EXPECT_EQ(e.code, 0) << e.output;
  e = run_tool("deploy",
               "--quiet --perception gt --motion static --duration 0.5 --max-rcm-error 0.02 "
               "--allow-unsafe-limits --out " +
                   d2.string(),
               "unsafe2");
  EXPECT_EQ(e.code, 0) << e.output;
  EXPECT_TRUE(fs::exists(d2 / "report.json"));
}

TEST(DeploySignals, SigtermStopsTheArmWritesEveryTickAndTheReportAndExits143) {
  SignalledRun run;
  ASSERT_NO_FATAL_FAILURE(signal_ur_run("sigterm", 5.0, SIGTERM, run));
  const fs::path& dir = run.dir;
  const double t_signal = run.t_signal;
  const Exit& e = run.exit;
  EXPECT_EQ(e.code, 143) << e.output;
  EXPECT_NE(e.output.find("SIGTERM"), std::string::npos) << e.output;
  EXPECT_TRUE(run.got_stop);
  // The log has every tick the run made (the report's count), in order of the controller's clock
  // (which the loop may skip ahead on when it falls behind), from seconds before the signal to
  // after it, and ends at rest after the ramp-down (kEventStopping), before the stopl.
  const Csv log = read_csv(dir / "deploy_log.csv");
  ASSERT_GT(log.rows.size(), 100u);
  const int t = log.col("time"), ev = log.col("events");
  expect_in_time_order(log);
  EXPECT_LE(log.rows.front()[t], run.t_first_command);  // from the run's first tick
  EXPECT_LT(log.rows.front()[t], t_signal - 3.0);
  EXPECT_GE(log.rows.back()[t], t_signal);
  EXPECT_LE(log.rows.back()[t], run.stop_time_s);
  const std::vector<double>& last = log.rows.back();
  for (const char* c : {"cmd_vx", "cmd_vy", "cmd_vz", "cmd_wx", "cmd_wy", "cmd_wz"})
    EXPECT_EQ(last[log.col(c)], 0.0) << c;
  EXPECT_TRUE(static_cast<std::uint32_t>(last[ev]) & lapfov::runtime::kEventStopping);
  long ramp = 0;
  for (const auto& row : log.rows)
    ramp += (static_cast<std::uint32_t>(row[ev]) & lapfov::runtime::kEventStopping) != 0;
  std::printf(
      "SIGTERM at controller time %.3f s: %zu ticks logged (%.3f .. %.3f s), %ld of them "
      "ramping down, stopl at %.3f s\n",
      t_signal, log.rows.size(), log.rows.front()[t], last[t], ramp, run.stop_time_s);
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_TRUE(s["interrupted"].get<bool>());
  EXPECT_EQ(s["stop_request"].get<int>(), SIGTERM);
  EXPECT_EQ(s["control"]["ticks"].get<std::size_t>(), log.rows.size());
  EXPECT_TRUE(fs::exists(dir / "report.md"));
}

TEST(DeploySignals, SigkillLosesAtMostTheLastSecondOfTheLog) {
  SignalledRun run;
  ASSERT_NO_FATAL_FAILURE(signal_ur_run("sigkill", 3.0, SIGKILL, run));
  const double t_kill = run.t_signal;
  EXPECT_EQ(run.exit.signal, SIGKILL);
  const Csv log = read_csv(run.dir / "deploy_log.csv");
  ASSERT_FALSE(log.rows.empty());
  const double last = log.rows.back()[log.col("time")];
  RecordProperty("lost_s", std::to_string(t_kill - last));
  std::printf("SIGKILL at controller time %.3f s: the log on disk ends at %.3f s (%.3f s lost)\n",
              t_kill, last, t_kill - last);
  EXPECT_GE(last, t_kill - 1.0) << "killed at " << t_kill << " s, log ends at " << last << " s";
  expect_in_time_order(log);
}

TEST(DeploySignals, SigintOnTheSimulatorExits130WithTheReportMarkedInterrupted) {
  // The simulated arm paces itself by the wall clock; the signal goes once the streamed log on
  // disk shows 2 s of robot time (the log is written while the run goes).
  const fs::path dir = out_dir("sigint");
  const pid_t pid =
      spawn("deploy", "--quiet --perception gt --motion static --duration 20 --out " + dir.string(),
            dir / "output.txt");
  bool running = false;
  for (int i = 0; i < 6000 && !running; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const Csv log = read_csv(dir / "deploy_log.csv");
    running = !log.rows.empty() && log.rows.back()[log.col("time")] >= 2.0;
    int st = 0;
    if (::waitpid(pid, &st, WNOHANG) == pid) break;
  }
  ASSERT_TRUE(running) << "no streamed log reached 2 s";
  ::kill(pid, SIGINT);
  const Exit e = wait_for(pid, dir / "output.txt");
  EXPECT_EQ(e.code, 130) << e.output;
  EXPECT_NE(e.output.find("SIGINT"), std::string::npos) << e.output;
  const Csv log = read_csv(dir / "deploy_log.csv");
  ASSERT_FALSE(log.rows.empty());
  const int t = log.col("time");
  for (std::size_t i = 1; i < log.rows.size(); ++i)  // the simulator's clock: every tick
    ASSERT_NEAR(log.rows[i][t] - log.rows[i - 1][t], 0.008, 1e-9) << "row " << i;
  EXPECT_LT(log.rows.back()[t], 19.0);
  EXPECT_EQ(log.rows.back()[log.col("cmd_wz")], 0.0);
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_TRUE(s["interrupted"].get<bool>());
  EXPECT_EQ(s["stop_request"].get<int>(), SIGINT);
  EXPECT_EQ(s["control"]["ticks"].get<std::size_t>(), log.rows.size());
}
