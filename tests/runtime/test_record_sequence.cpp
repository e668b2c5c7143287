// record_sequence as a process on the simulator: the recording passes warp_check, a SIGKILL
// part-way keeps every frame it reported written, SIGTERM closes the file and exits 143, and bad
// input gives one clear line, exit 2 and no file.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "../common/fake_ur_controller.hpp"
#include "../common/run_tool.hpp"
#include "lapfov/data/sequence.hpp"

namespace lapfov::testing {
namespace {

class RecordSequence : public DirTest {
 protected:
  RecordSequence() : DirTest("lapfov_record_seq_") {}

  // Starts `args` of record_sequence with its stdout on a pipe; returns the pid.
  pid_t spawn(const std::string& args, FILE** out) {
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::dup2(fds[1], STDOUT_FILENO);
      ::close(fds[0]);
      ::close(fds[1]);
      const std::string cmd = "exec " + bin("record_sequence ") + args + " 2>/dev/null";
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(fds[1]);
    *out = ::fdopen(fds[0], "r");
    return pid;
  }

  // Reads "record_sequence: frame K/N written" lines until K reaches `until`; returns the last K.
  static int read_until(FILE* out, int until) {
    char line[256];
    int k = 0;
    while (k < until && std::fgets(line, sizeof line, out))
      std::sscanf(line, "record_sequence: frame %d", &k);
    return k;
  }
};

TEST_F(RecordSequence, DrivenRecordingPassesWarpCheck) {
  const ToolRun r = run_command(
      bin("record_sequence --out " + p("r.h5") + " --frames 12 --truth --time-scale 10 --quiet" +
          " --tool-seg-model " + LAPFOV_SOURCE_DIR + "/weights/seg_tool_phantom.pt"),
      p("r.log"));
  ASSERT_EQ(r.code, 0) << r.output;
  const data::SequenceFile f(p("r.h5"));
  EXPECT_EQ(f.meta("rec000").num_frames, 12);
  ASSERT_TRUE(f.meta("rec000").has_tool_mask);
  // The tool segmenter's masks cover the instrument: most of the rendered tip lies inside them.
  for (int i = 0; i < 12; i += 4) {
    const data::Frame fr = f.read_frame("rec000", i);
    const int tip = cv::countNonZero(fr.tip_mask);
    cv::Mat both;
    cv::bitwise_and(fr.tip_mask, fr.tool_mask, both);
    ASSERT_GT(tip, 0) << "frame " << i;
    EXPECT_GT(cv::countNonZero(both), tip / 2) << "frame " << i;
  }
  const nlohmann::json rep = nlohmann::json::parse(std::ifstream(p("r.h5") + ".json"));
  EXPECT_EQ(rep["frames"], 12);
  EXPECT_LT(rep["max_rcm_error_m"].get<double>(), 1e-4);
  // Frames 0 -> 8 (~8 mm apart) warped with the rendered depth and the recorded poses: the
  // error drops well below the unwarped one, and below the 0.13 that synth_phantom's own files
  // give on the same baseline (docs/RESULTS.md): pictures and poses belong together.
  const ToolRun w = run_command(
      bin("warp_check --data " + p("r.h5") + " -m 0 -n 8 --out " + p("wc")), p("w.log"));
  ASSERT_EQ(w.code, 0) << w.output;
  const nlohmann::json wc = nlohmann::json::parse(std::ifstream(p("wc/warp_check.json")));
  const double warped = wc["mean_error_valid"].get<double>(),
               raw = wc["mean_error_without_warp"].get<double>();
  EXPECT_LT(warped, 0.13);
  EXPECT_LT(warped, 0.7 * raw);
}

TEST_F(RecordSequence, DrivesAUrArmThroughTheRealTimeInterface) {
  FakeUrController controller;  // a UR controller's real-time port on loopback
  ASSERT_TRUE(controller.listening());
  const ToolRun r = run_command(
      bin("record_sequence --backend urscript --ur-port " + std::to_string(controller.port()) +
          " --out " + p("u.h5") + " --frames 6 --quiet"),
      p("u.log"));
  controller.stop();
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_GT(controller.speedl_lines(), 50);
  EXPECT_TRUE(controller.got_stop());
  const data::SequenceFile f(p("u.h5"));
  ASSERT_EQ(f.meta("rec000").num_frames, 6);
  // The logged poses are the controller's, ~1 mm of camera travel apart.
  const auto& P = f.poses("rec000");
  const Eigen::Matrix4d X = f.meta("rec000").T_ee_cam;
  for (std::size_t i = 1; i < P.size(); ++i) {
    const double step =
        ((P[i] * X).topRightCorner<3, 1>() - (P[i - 1] * X).topRightCorner<3, 1>()).norm();
    EXPECT_NEAR(step, 1e-3, 3e-4) << "frame " << i;
  }
}

TEST_F(RecordSequence, FollowModeRecordsHandEyeViewsWithACameraOnlyCalibration) {
  // What calibrate_camera writes before the hand-eye calibration: K and image_size, no T_ee_cam.
  std::ofstream(p("camera.yaml")) << "K: [[228.5, 0, 160], [0, 228.5, 128], [0, 0, 1]]\n"
                                     "image_size: [320, 256]\n";
  const ToolRun r = run_command(bin("record_sequence --mode follow --duration 0.5 --out " +
                                    p("f.h5") + " --calibration " + p("camera.yaml")),
                                p("f.log"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("has no T_ee_cam"), std::string::npos) << r.output;
  const data::SequenceFile f(p("f.h5"));
  EXPECT_GE(f.meta("rec000").num_frames, 1);   // how many in 0.5 s depends on the machine
  EXPECT_LE(f.meta("rec000").num_frames, 16);  // at most one per 30 Hz period of robot time
  EXPECT_EQ(f.meta("rec000").T_ee_cam, Eigen::Matrix4d::Identity());
  EXPECT_DOUBLE_EQ(f.meta("rec000").K(0, 0), 228.5);
  // Driving the arm about the trocar needs the hand-eye: refused, naming it.
  const ToolRun d = run_command(
      bin("record_sequence --out " + p("d.h5") + " --calibration " + p("camera.yaml")), p("d.log"));
  EXPECT_EQ(d.code, 2) << d.output;
  EXPECT_NE(d.output.find("T_ee_cam"), std::string::npos) << d.output;
  EXPECT_FALSE(std::filesystem::exists(p("d.h5")));
}

TEST_F(RecordSequence, SigkillPartWayKeepsEveryFrameItReportedWritten) {
  FILE* out = nullptr;
  const pid_t pid = spawn("--out " + p("k.h5") + " --frames 200 --time-scale 10", &out);
  const int reported = read_until(out, 5);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  std::fclose(out);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  ASSERT_EQ(reported, 5);
  const data::SequenceFile f(p("k.h5"));
  EXPECT_TRUE(f.meta("rec000").recovered);
  EXPECT_GE(f.meta("rec000").num_frames, reported);
  for (int i = 0; i < f.meta("rec000").num_frames; ++i)
    EXPECT_FALSE(f.read_frame("rec000", i).image.empty());
  // The tools read it like any sequence.
  const ToolRun r =
      run_command(bin("inspect_sequence " + p("k.h5")), p("i.log"), Capture::kStdoutAndStderr);
  EXPECT_EQ(r.code, 0) << r.output;
}

TEST_F(RecordSequence, SigtermStopsTheArmClosesTheFileAndExits143) {
  FILE* out = nullptr;
  const pid_t pid = spawn("--out " + p("t.h5") + " --frames 200 --time-scale 10", &out);
  const int reported = read_until(out, 3);
  ::kill(pid, SIGTERM);
  char line[256];
  int last = reported;
  while (std::fgets(line, sizeof line, out)) std::sscanf(line, "record_sequence: frame %d", &last);
  int status = 0;
  ::waitpid(pid, &status, 0);
  std::fclose(out);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 143);
  const data::SequenceFile f(p("t.h5"));
  EXPECT_FALSE(f.meta("rec000").recovered);
  EXPECT_EQ(f.meta("rec000").num_frames, last);
  const nlohmann::json rep = nlohmann::json::parse(std::ifstream(p("t.h5") + ".json"));
  EXPECT_EQ(rep["stop_reason"], "stop request");
}

TEST_F(RecordSequence, BadInputGivesOneLineExit2AndNoFile) {
  struct Case {
    std::string args, says;
  };
  const std::string out = " --out " + p("bad.h5");
  for (const Case& c : std::vector<Case>{
           {"--source camera --input 0", "needs --calibration"},
           {"--frames 1", "--frames"},
           {"--max-linear-speed 5", "--max-linear-speed 5"},
           {"--step-mm 50", "--step-mm"},
           {"--backend sim --source camera --calibration " + p("none.yaml") + " --input 0",
            "none.yaml"},
           {"--mode wander", "--mode"},
           {"--tool-seg-model " + p("none.pt"), "none.pt"},
           {"--pivot-deg 0 --insertion-mm 0", "cannot both be 0"},
           {"--truth --source camera --calibration x.yaml --input 0", "--truth"}}) {
    const ToolRun r = run_command(bin("record_sequence " + c.args + out), p("b.log"));
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << c.args << ": " << r.output;
    EXPECT_LE(std::count(r.output.begin(), r.output.end(), '\n'), 2) << r.output;
    EXPECT_FALSE(std::filesystem::exists(p("bad.h5"))) << c.args;
  }
  const ToolRun r = run_command(bin("record_sequence --out " + p("missing/x.h5")), p("m.log"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("missing/x.h5"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace lapfov::testing
