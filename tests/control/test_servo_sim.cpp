#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "common/run_tool.hpp"

namespace fs = std::filesystem;

namespace {
const std::string kSim = std::string(LAPFOV_BIN_DIR) + "/servo_sim";

int run(const std::string& args) {
  const fs::path log = lapfov::testing::process_temp_dir() / "lapfov_test_servo_sim.log";
  return lapfov::testing::run_command(kSim + " --quiet " + args, log).code;
}

fs::path out_dir(const std::string& name) {
  const fs::path p = lapfov::testing::process_temp_dir() / ("lapfov_test_servo_sim_" + name);
  fs::remove_all(p);
  return p;
}

nlohmann::json summary(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return nlohmann::json::parse(in);
}
}  // namespace

TEST(ServoSim, RelocateConvergesInsideTheTargetBandAndHoldsTheRcm) {
  const fs::path dir = out_dir("relocate");
  ASSERT_EQ(run("--motion relocate --out " + dir.string()), 0);
  const auto s = summary(dir);
  EXPECT_LT(s["segments_worst_final_error_px"].get<double>(), 5.0);
  EXPECT_GE(s["segments_final_depth_range_m"][0].get<double>(), 0.08);
  EXPECT_LE(s["segments_final_depth_range_m"][1].get<double>(), 0.12);
  EXPECT_LT(s["max_rcm_error_m"].get<double>(), 0.5e-3);
  EXPECT_EQ(s["safety_fault"].get<std::string>(), "none");
  EXPECT_TRUE(fs::exists(dir / "errors.png"));
  // SPEC §4 log columns.
  std::ifstream csv(dir / "servo_log.csv");
  std::string header;
  std::getline(csv, header);
  for (const char* col :
       {"time,", "T_base_ee_00,", "T_base_ee_23,", "T_base_cam_00,", "T_base_cam_23,",
        "tip_base_x,", "tip_base_z,", "measured_tip_u,", "target_tip_u,", "target_depth_m,",
        "cmd_vx,", "cmd_wz,", "misorientation_deg,", "rcm_error_m,"})
    EXPECT_NE(header.find(col), std::string::npos) << col;
}

TEST(ServoSim, SpiralSideBySideMrcKeepsTheOrientation) {
  double mis[3];
  const char* modes[3] = {"none", "ivp", "mrc"};
  for (int i = 0; i < 3; ++i) {
    const fs::path dir = out_dir(std::string("spiral_") + modes[i]);
    ASSERT_EQ(
        run(std::string("--motion spiral --orientation ") + modes[i] + " --out " + dir.string()),
        0);
    mis[i] = summary(dir)["misorientation_max_deg"].get<double>();
    EXPECT_LT(summary(dir)["max_rcm_error_m"].get<double>(), 0.5e-3);
  }
  RecordProperty("misorientation_max_deg_none", std::to_string(mis[0]));
  RecordProperty("misorientation_max_deg_ivp", std::to_string(mis[1]));
  RecordProperty("misorientation_max_deg_mrc", std::to_string(mis[2]));
  EXPECT_LE(mis[2], 2.0);
  EXPECT_GT(mis[0], 10.0 * mis[2]);  // the unconstrained roll drift is an order larger
  EXPECT_LT(mis[2], mis[1]);
}

// --quiet means no output at all on success (the progress's final "done" line included).
TEST(ServoSim, QuietPrintsNothing) {
  const fs::path dir = out_dir("quiet");
  const auto r = lapfov::testing::run_command(
      kSim + " --quiet --motion static --duration 0.2 --out " + dir.string(),
      lapfov::testing::process_temp_dir() / "lapfov_test_servo_sim_quiet.log",
      lapfov::testing::Capture::kStdoutAndStderr);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, "");
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
}

TEST(ServoSim, BadInputExitsWithCode2) {
  EXPECT_EQ(run("--rate 250"), 2);
  EXPECT_EQ(run("--motion zigzag"), 2);
  EXPECT_EQ(run("--orientation sideways --duration 1"), 2);
  EXPECT_EQ(run("--config /nonexistent.yaml"), 2);
  EXPECT_EQ(run("--duration 0.001"), 2);  // shorter than one control period: no tick to report
  EXPECT_EQ(run("--duration -1"), 2);
  EXPECT_EQ(run("--duration inf"), 2);   // every tick is kept: a bounded run only
  EXPECT_EQ(run("--duration 1201"), 2);  // 150 125 ticks at 125 Hz, above the cap
}
