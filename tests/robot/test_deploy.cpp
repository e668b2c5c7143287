// deploy end to end: the closed loop on the rendered phantom with ground-truth perception (no
// trained weights needed), and one-line errors with a non-zero exit on bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {
const std::string kDeploy = std::string(LAPFOV_BIN_DIR) + "/deploy";

struct Result {
  int code = -1;
  std::string output;
};

Result run(const std::string& args) {
  const fs::path log = fs::temp_directory_path() / "lapfov_test_deploy_output.txt";
  const int rc =
      std::system((kDeploy + " --quiet " + args + " > " + log.string() + " 2>&1").c_str());
  Result r;
  r.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::ifstream in(log);
  r.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return r;
}

fs::path out_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("lapfov_test_deploy_" + name);
  fs::remove_all(p);
  return p;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}
}  // namespace

TEST(Deploy, ClosedLoopWithGroundTruthPerceptionConvergesAndHoldsTheRcm) {
  const fs::path dir = out_dir("gt");
  const fs::path video = dir / "annotated.avi";
  fs::create_directories(dir);
  const Result r = run("--perception gt --motion static --duration 12 --camera-rate 15 --out " +
                       dir.string() + " --video " + video.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  RecordProperty("final_error_px", std::to_string(s["final_error_px"].get<double>()));
  RecordProperty("final_depth_m", std::to_string(s["final_depth_m"].get<double>()));
  RecordProperty("max_rcm_error_m", std::to_string(s["max_rcm_error_m"].get<double>()));
  RecordProperty("perception_rate_hz", std::to_string(s["perception"]["rate_hz"].get<double>()));
  // The tool is still: the measured tip reaches the target, the true depth the band, the RCM
  // stays on the trocar, and perception delivered frames at a useful rate.
  EXPECT_LT(s["final_measured_error_px"].get<double>(), 5.0);
  EXPECT_LT(s["final_error_px"].get<double>(), 10.0);  // truth point vs mask centroid bias
  EXPECT_GE(s["final_depth_m"].get<double>(), 0.08);
  EXPECT_LE(s["final_depth_m"].get<double>(), 0.12);
  EXPECT_LT(s["max_rcm_error_m"].get<double>(), 1e-3);
  EXPECT_EQ(s["safety"]["fault"].get<std::string>(), "none");
  EXPECT_GT(s["perception"]["rate_hz"].get<double>(), 3.0);
  EXPECT_EQ(s["perception"]["no_tip_frames"].get<long>(), 0);
  EXPECT_TRUE(fs::exists(dir / "errors.png"));
  EXPECT_TRUE(fs::exists(dir / "report.md"));
  EXPECT_GT(fs::file_size(video), 10000u);
  std::ifstream csv(dir / "deploy_log.csv");
  std::string header;
  std::getline(csv, header);
  for (const char* col : {"time,", "T_base_ee_00,", "T_base_cam_23,", "tip_base_x,",
                          "measured_tip_u,", "target_tip_u,", "target_depth_m,", "cmd_vx,",
                          "cmd_wz,", "misorientation_deg,", "rcm_error_m,", "frame,"})
    EXPECT_NE(header.find(col), std::string::npos) << col;
}

TEST(Deploy, BadInputGivesOneLineAndANonZeroExit) {
  const fs::path dir = out_dir("bad");
  {
    const Result r =
        run("--perception models --seg-model /nonexistent/seg.pt --out " + dir.string());
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(lines(r.output), 1) << r.output;
    EXPECT_NE(r.output.find("/nonexistent/seg.pt"), std::string::npos) << r.output;
  }
  {
    const fs::path junk = dir / "not_a_video.mp4";
    fs::create_directories(dir);
    std::ofstream(junk) << "this is not a video";
    const Result r = run("--source video --input " + junk.string() + " --out " + dir.string());
    EXPECT_NE(r.code, 0);
    EXPECT_EQ(lines(r.output), 1) << r.output;
    EXPECT_NE(r.output.find("not_a_video.mp4"), std::string::npos) << r.output;
  }
  for (const char* args :
       {"--rate 250", "--motion zigzag", "--backend ros", "--source video",
        "--source video --input x.mp4 --backend urscript", "--config /nonexistent.yaml"}) {
    const Result r = run(std::string(args) + " --out " + dir.string());
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_EQ(lines(r.output), 1) << args << ": " << r.output;
  }
}
