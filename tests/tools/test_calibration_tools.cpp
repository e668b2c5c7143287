// calibrate_camera and calibrate_hand_eye as a user runs them, on views synth_board rendered
// with exact ground truth: the YAML they write reads back through read_calibration_yaml with K
// within 0.5 % and T_ee_cam within 1 mm / 0.2 deg of the truth (0.1 mm / 0.05 deg pose noise);
// every bad input exits 2 with one error line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <iterator>

#include "common/run_tool.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/pose_import.hpp"

namespace fs = std::filesystem;
namespace data = lapfov::data;
namespace core = lapfov::core;

namespace {

std::string q(const fs::path& p) {
  return "'" + p.string() + "'";
}

using lapfov::testing::ToolRun;

// One of this build's tools, stdout and stderr captured in dir/tool.log.
ToolRun run(const std::string& cmd, const fs::path& dir) {
  using namespace lapfov::testing;
  return run_command(bin(cmd), dir / "tool.log", Capture::kStdoutAndStderr);
}

fs::path per_test_dir() {
  return lapfov::testing::per_test_dir("lapfov_calib_tools_");
}

// The tool refused with exit code 2 and one error line naming `needle`.
void expect_refusal(const ToolRun& r, const std::string& needle) {
  EXPECT_EQ(r.code, 2) << r.output;
  std::istringstream in(r.output);
  std::string line;
  int errors = 0;
  while (std::getline(in, line))
    if (line.find("error:") != std::string::npos) {
      ++errors;
      EXPECT_NE(line.find(needle), std::string::npos) << "missing '" << needle << "' in: " << line;
    }
  EXPECT_EQ(errors, 1) << r.output;
}

fs::path synth(const fs::path& dir, const std::string& name, const std::string& args) {
  const fs::path out = dir / name;
  const ToolRun r = run("synth_board --out " + q(out) + " " + args, dir);
  EXPECT_EQ(r.code, 0) << r.output;
  return out;
}

void expect_T_ee_cam_near(const fs::path& calib, const data::Calibration& truth) {
  const auto c = data::read_calibration_yaml(calib.string());
  const Eigen::Matrix4d d = core::inverse(truth.T_ee_cam) * c.T_ee_cam;
  EXPECT_LT(core::rotation_angle(d.topLeftCorner<3, 3>()) * 180 / M_PI, 0.2) << calib;
  EXPECT_LT((c.T_ee_cam.topRightCorner<3, 1>() - truth.T_ee_cam.topRightCorner<3, 1>()).norm(),
            1e-3)
      << calib;
}

// Folder + pose CSV, and (hdf5) the same views as an HDF5 sequence whose frames carry T_base_ee.
void camera_then_hand_eye(const std::string& board_args, bool hdf5) {
  const fs::path dir = per_test_dir();
  const fs::path v = synth(dir, "views",
                           board_args +
                               " --views 16 --dist -0.12,0.03,0,0,0 --cx-offset 5 --cy-offset -3 "
                               "--pose-noise-mm 0.1 --pose-noise-deg 0.05" +
                               (hdf5 ? " --h5 " + q(dir / "views.h5") : std::string()));
  ToolRun r = run("calibrate_camera " + q(v / "images") + " " + board_args + " --out " +
                      q(dir / "camera.yaml") + " --truth " + q(v / "truth.yaml"),
                  dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "camera.png"));
  const auto truth = data::read_calibration_yaml((v / "truth.yaml").string());
  const auto cam = data::read_calibration_yaml((dir / "camera.yaml").string(), false);
  EXPECT_FALSE(cam.has_T_ee_cam);
  EXPECT_EQ(cam.image_width, 640);
  for (int i = 0; i < 2; ++i)
    for (int j = i; j < 3; ++j) {
      if (truth.K(i, j) == 0.0) continue;
      EXPECT_LT(std::abs(cam.K(i, j) / truth.K(i, j) - 1), 0.005) << "K(" << i << "," << j << ")";
    }

  r = run("calibrate_hand_eye " + q(v / "images") + " " + board_args + " --poses " +
              q(v / "poses.csv") + " --camera " + q(dir / "camera.yaml") + " --out " +
              q(dir / "calib.yaml") + " --truth " + q(v / "truth.yaml"),
          dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* m : {"tsai", "park", "horaud", "andreff", "daniilidis"})
    EXPECT_NE(r.output.find(m), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "calib.png"));
  expect_T_ee_cam_near(dir / "calib.yaml", truth);
  // K carried over unchanged.
  EXPECT_LT((data::read_calibration_yaml((dir / "calib.yaml").string()).K - cam.K).norm(), 1e-6);
  if (!hdf5) return;
  r = run("calibrate_hand_eye " + q(dir / "views.h5") + " " + board_args + " --camera " +
              q(dir / "camera.yaml") + " --out " + q(dir / "calib_h5.yaml"),
          dir);
  ASSERT_EQ(r.code, 0) << r.output;
  expect_T_ee_cam_near(dir / "calib_h5.yaml", truth);
}

}  // namespace

TEST(CalibrationTools, ChessboardCameraThenHandEye) {
  camera_then_hand_eye("", true);
}

TEST(CalibrationTools, CharucoCameraThenHandEye) {
  camera_then_hand_eye("--board charuco", false);
}

// Small views (320x240) keep the refusal tests fast; the board still fills a good part of them.
constexpr const char* kSmall = " --width 320 --height 240 --distance-min 0.3 --distance-max 0.45";

TEST(CalibrationTools, CameraBadInputsGiveOneLine) {
  const fs::path dir = per_test_dir();
  expect_refusal(run("calibrate_camera " + q(dir / "nothing") + " --out " + q(dir / "c.yaml"), dir),
                 "no such file or folder");
  expect_refusal(
      run("calibrate_camera " + q(dir) + " --board square --out " + q(dir / "c.yaml"), dir),
      "--board");
  expect_refusal(
      run("calibrate_camera " + q(dir) + " --squares-x 8 --out " + q(dir / "c.yaml"), dir),
      "odd squares_x + squares_y");
  expect_refusal(run("calibrate_camera " + q(dir) + " --out " + q(dir / "no" / "c.yaml"), dir),
                 "--out");
  const fs::path few = synth(dir, "few", std::string("--views 4") + kSmall);
  expect_refusal(run("calibrate_camera " + q(few / "images") + " --out " + q(dir / "c.yaml"), dir),
                 "too few views");
  const fs::path flat = synth(dir, "flat", std::string("--views 9 --pattern flat") + kSmall);
  expect_refusal(run("calibrate_camera " + q(flat / "images") + " --min-coverage 0.1 --out " +
                         q(dir / "c.yaml"),
                     dir),
                 "orientation varies by only");
  expect_refusal(run("calibrate_camera 0 --live --out " + q(dir / "c.yaml"), dir),
                 "--live: give --max-views or --max-frames");
  expect_refusal(
      run("calibrate_camera /dev/video_lapfov_none --live --max-views 3 --out " + q(dir / "c.yaml"),
          dir),
      "camera /dev/video_lapfov_none: cannot open the V4L2 device");
  EXPECT_FALSE(fs::exists(dir / "c.yaml"));
}

TEST(CalibrationTools, SynthBoardBadInputsGiveOneLine) {
  const fs::path dir = per_test_dir();
  for (const auto& [args, says] : std::vector<std::pair<std::string, std::string>>{
           {"--board hexagon", "--board"},
           {"--pattern spiral", "--pattern"},
           {"--squares-x 1", "3x3"},
           {"--width 10", "--width/--height"},
           {"--hfov-deg 300", "--hfov-deg"},
           {"--aspect 0", "--aspect"},
           {"--distance-min 0.5 --distance-max 0.2", "--distance-min"},
           {"--square 0.2 --distance-min 0.05 --distance-max 0.06",
            "cannot see the whole board"}}) {
    expect_refusal(run("synth_board --out " + q(dir / "b") + " " + args, dir), says);
    EXPECT_FALSE(fs::exists(dir / "b" / "images")) << args;
  }
}

// A live camera as the input: GStreamer's test source shows no board, so after --max-frames the
// views are too few; the frames were read live (the progress line counts them).
TEST(CalibrationTools, CameraFromALiveSource) {
  const fs::path dir = per_test_dir();
  const ToolRun r =
      run("calibrate_camera --live 'videotestsrc is-live=true ! "
          "video/x-raw,width=160,height=120,framerate=30/1' --max-frames 6 --out " +
              q(dir / "c.yaml"),
          dir);
  if (r.output.find("cannot open the GStreamer pipeline") != std::string::npos)
    GTEST_SKIP() << "no GStreamer test pipeline here: " << r.output;
  expect_refusal(r, "too few views: the board was found in 0");
  EXPECT_NE(r.output.find("done 6 frames"), std::string::npos) << r.output;
}

TEST(CalibrationTools, HandEyeBadInputsGiveOneLine) {
  const fs::path dir = per_test_dir();
  // The camera file: the truth synth_board wrote.
  const fs::path good = synth(dir, "good", std::string("--views 3") + kSmall);
  const std::string cam = q(good / "truth.yaml");
  const fs::path tr =
      synth(dir, "translate", std::string("--views 6 --pattern translate") + kSmall);
  // calibrate_hand_eye on the images of `views`, with `poses` (empty: no --poses) and `camera`.
  auto hand_eye = [&](const fs::path& views, const std::string& poses, const std::string& camera) {
    return run("calibrate_hand_eye " + q(views / "images") +
                   (poses.empty() ? "" : " --poses " + poses) + " --camera " + camera + " --out " +
                   q(dir / "h.yaml"),
               dir);
  };
  expect_refusal(hand_eye(tr, q(tr / "poses.csv"), cam), "pure translation");
  const fs::path ax = synth(dir, "axis", std::string("--views 6 --pattern one-axis") + kSmall);
  expect_refusal(hand_eye(ax, q(ax / "poses.csv"), cam), "about one axis");
  expect_refusal(hand_eye(good, "", cam), "--poses");
  expect_refusal(hand_eye(good, q(tr / "poses.csv"), cam), "frame-count mismatch");
  expect_refusal(hand_eye(good, q(good / "poses.csv"), q(dir / "none.yaml")),
                 "cannot open calibration file");
  expect_refusal(hand_eye(good, q(good / "poses.csv"), cam), "too few pose-logged views");
  EXPECT_FALSE(fs::exists(dir / "h.yaml"));
}
