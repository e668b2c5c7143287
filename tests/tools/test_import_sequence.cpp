// End-to-end tests of the data tools as a user runs them: exit codes and the one-line errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/run_tool.hpp"
#include "lapfov/data/sequence.hpp"

namespace fs = std::filesystem;

namespace {

using lapfov::testing::ToolRun;

// Runs `args` (a tool name and its arguments) from the folder `cwd` (empty: this one).
ToolRun run(const std::string& args, const fs::path& cwd = {}) {
  return lapfov::testing::run_command(
      (cwd.empty() ? "" : "cd '" + cwd.string() + "' && ") + lapfov::testing::bin(args),
      lapfov::testing::process_temp_dir() / "lapfov_tool.log");
}

class ImportSequence : public lapfov::testing::DirTest {
 protected:
  ImportSequence() : DirTest("lapfov_import_", {"img"}) {}
  void SetUp() override {
    DirTest::SetUp();
    for (int i = 0; i < 3; ++i) {
      cv::Mat im(24, 32, CV_8UC3, cv::Scalar(10 * i, 20, 30 + i));
      cv::imwrite((dir_ / "img" / ("f" + std::to_string(i) + ".png")).string(), im);
    }
    write("poses.csv",
          "t,x,y,z,qx,qy,qz,qw\n0,0.1,0,0.3,0,0,0,1\n0.1,0.101,0,0.3,0,0,0,1\n0.2,0.102,0,0.3,0,0,"
          "0,1\n");
    write("calib.yaml",
          "K: [[30, 0, 16], [0, 30, 12], [0, 0, 1]]\ndist: [0.01, 0, 0, 0, 0]\n"
          "T_ee_cam: [[1,0,0,0],[0,1,0,0],[0,0,1,0.3],[0,0,0,1]]\n");
  }
  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  // What an import left in the folder under the output's name (out.h5, out.h5.partial-*).
  std::vector<std::string> outputs() const {
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().filename().string().rfind("out.h5", 0) == 0)
        found.push_back(e.path().filename().string());
    return found;
  }
  // Each mistake: exit 2, one line holding `needle`, and no output file, partial or not.
  void expect_refused(const std::string& c, const std::string& needle) const {
    const ToolRun r = run(c);
    EXPECT_EQ(r.code, 2) << c << "\n" << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << "stderr: " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1)
        << "one line expected: " << r.output;
    EXPECT_TRUE(outputs().empty()) << c << " left " << outputs().front();
  }
  std::string cmd(const std::string& poses, const std::string& calib,
                  const std::string& src = "") const {
    return "import_sequence " + (src.empty() ? "--images " + p("img") : src) + " --poses " + poses +
           " --calib " + calib + " --out " + p("out.h5");
  }
};

}  // namespace

TEST_F(ImportSequence, RoundTripOfImagesAndPoses) {
  const ToolRun r = run(cmd(p("poses.csv"), p("calib.yaml")));
  ASSERT_EQ(r.code, 0) << r.output;
  lapfov::data::SequenceFile f(p("out.h5"));
  ASSERT_EQ(f.names().size(), 1u);
  const auto& m = f.meta(f.names()[0]);
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_EQ(m.width, 32);
  EXPECT_DOUBLE_EQ(m.K(0, 0), 30.0);
  EXPECT_DOUBLE_EQ(m.T_ee_cam(2, 3), 0.3);
  const auto fr = f.read_frame(m.name, 2);
  EXPECT_EQ(fr.image.at<cv::Vec3b>(0, 0), cv::Vec3b(32, 20, 20));  // RGB of BGR (20,20,32)
  EXPECT_DOUBLE_EQ(fr.T_base_ee(0, 3), 0.102);
  EXPECT_DOUBLE_EQ(fr.timestamp_s, 0.2);
  EXPECT_FALSE(m.has_tool_mask);
  EXPECT_TRUE(fr.tool_mask.empty());
}

#ifdef LAPFOV_TEST_IMPORT_SEG
// --tool-seg-model writes the segmenter's instrument masks as /tool_mask (0/255, frame size),
// what train_robodepth --tool-weight reads. On rendered phantom frames they must match the
// renderer's own tool masks (IoU > 0.7; the card of the shipped tool segmenter gives 0.86 ± 0.10
// on Set 1); without `--tool-seg-model` no mask is written (RoundTrip above).
TEST_F(ImportSequence, WritesToolMasksFromASegmenter) {
  const std::string h5 = p("phantom.h5");
  ASSERT_EQ(
      run("synth_phantom sequences --out " + h5 + " --num-sequences 1 --frames 3 --seed 5").code,
      0);
  lapfov::data::SequenceFile src(h5);
  const std::string name = src.names().at(0);
  fs::create_directories(dir_ / "phantom");
  std::vector<cv::Mat> gt;
  for (int i = 0; i < 3; ++i) {
    const auto fr = src.read_frame(name, i);
    cv::Mat bgr;
    cv::cvtColor(fr.image, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite((dir_ / "phantom" / ("f" + std::to_string(i) + ".png")).string(), bgr);
    gt.push_back(fr.tool_mask > 0);
  }
  const std::string model = std::string(LAPFOV_SOURCE_DIR) + "/weights/seg_tool_phantom.pt";
  const ToolRun r = run(cmd(p("poses.csv"), p("calib.yaml"), "--images " + p("phantom")) +
                        " --tool-seg-model " + model);
  ASSERT_EQ(r.code, 0) << r.output;
  lapfov::data::SequenceFile f(p("out.h5"));
  const auto& m = f.meta(f.names()[0]);
  EXPECT_TRUE(m.has_tool_mask);
  for (int i = 0; i < 3; ++i) {
    const auto fr = f.read_frame(m.name, i);
    ASSERT_EQ(fr.tool_mask.size(), fr.image.size());
    EXPECT_EQ(cv::countNonZero((fr.tool_mask != 0) & (fr.tool_mask != 255)), 0);
    const cv::Mat pred = fr.tool_mask > 0;
    const double inter = cv::countNonZero(pred & gt[i]), uni = cv::countNonZero(pred | gt[i]);
    ASSERT_GT(uni, 0.0);
    EXPECT_GT(inter / uni, 0.7) << "frame " << i;
  }
  const ToolRun bad = run(cmd(p("poses.csv"), p("calib.yaml")) + " --tool-seg-model " +
                          p("calib.yaml"));  // not a model: refused by name
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.output.find("calib"), std::string::npos) << bad.output;
}
#endif

TEST_F(ImportSequence, RejectsBadInputWithOneLine) {
  auto expect_error = [&](const std::string& c, const std::string& needle) {
    expect_refused(c, needle);
  };
  write("short.csv", "0,0.1,0,0.3,0,0,0,1\n0.1,0.101,0,0.3,0,0,0,1\n");
  expect_error(cmd(p("short.csv"), p("calib.yaml")), "frame-count mismatch: 2 poses for 3 frames");
  write("nan.csv", "0,0.1,0,0.3,0,0,0,1\n0.1,nan,0,0.3,0,0,0,1\n0.2,0.1,0,0.3,0,0,0,1\n");
  expect_error(cmd(p("nan.csv"), p("calib.yaml")), "nan.csv:2: non-finite value in pose");
  write("scaled.csv",
        "1.2,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n1,0,0,0,0,1,0,0,0,0,1,"
        "0,0,0,0,1\n");
  expect_error(cmd(p("scaled.csv"), p("calib.yaml")),
               "scaled.csv:1: pose is not a rigid transform");
  write("nohandeye.yaml", "K: [[30, 0, 16], [0, 30, 12], [0, 0, 1]]\n");
  expect_error(cmd(p("poses.csv"), p("nohandeye.yaml")), "T_ee_cam: missing");
  expect_error(cmd(p("missing.csv"), p("calib.yaml")), "missing.csv: cannot open pose file");
  write("broken.mp4", "this is not a video");
  expect_error(cmd(p("poses.csv"), p("calib.yaml"), "--video " + p("broken.mp4")),
               "broken.mp4: cannot read a frame (not a video?)");
  expect_error(cmd(p("poses.csv"), p("calib.yaml"), "--video " + p("nope.mp4")),
               "nope.mp4: no such file or folder");
  fs::create_directories(dir_ / "empty");
  expect_error(cmd(p("poses.csv"), p("calib.yaml"), "--images " + p("empty")), "no images found");
}

TEST(SynthPhantom, HelpAndBadFlags) {
  EXPECT_EQ(run("synth_phantom --help").code, 0);
  const ToolRun r =
      run("synth_phantom sequences --out " +
          (lapfov::testing::process_temp_dir() / "lapfov_never.h5").string() + " --frames 1");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--frames"), std::string::npos) << r.output;
}

namespace {
// synth_phantom sequences into a per-process file named after `name`, with `args`.
ToolRun synth_sequences(const std::string& name, const std::string& args, fs::path& out) {
  out = lapfov::testing::process_temp_dir() / ("lapfov_" + name + ".h5");
  return run("synth_phantom sequences --out " + out.string() + " " + args);
}
}  // namespace

TEST(SynthPhantom, WritesAReadableSequenceFile) {
  fs::path out;
  const ToolRun r = synth_sequences("synth", "--num-sequences 2 --frames 5 --seed 3", out);
  ASSERT_EQ(r.code, 0) << r.output;
  lapfov::data::SequenceFile f(out.string());
  ASSERT_EQ(f.names().size(), 2u);
  const auto& m = f.meta("seq000");
  EXPECT_EQ(m.num_frames, 5);
  EXPECT_TRUE(m.has_depth && m.has_tip_mask && m.has_tool_mask);
  const auto fr = f.read_frame("seq001", 4);
  EXPECT_GT(cv::countNonZero(fr.tip_mask), 0);
  double lo, hi;
  cv::minMaxLoc(fr.depth, &lo, &hi);
  EXPECT_GT(hi, 0.03);
}

// A set in which no frame shows the tip (a 4096x32 strip misses it) says so, and its summary
// records no depth range (it once printed and wrote "tip depth 1e+09..0 m").
TEST(SynthPhantom, NoVisibleTipIsSaidAndItsDepthRangeIsNull) {
  fs::path out;
  const ToolRun r =
      synth_sequences("synth_notip", "--num-sequences 1 --frames 2 --width 4096 --height 32", out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("no tip visible in any frame"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("1e+09"), std::string::npos) << r.output;
  std::ifstream in(out.string() + ".json");
  const std::string js((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(js.find("\"tip_depth_min_m\": null"), std::string::npos) << js;
  EXPECT_NE(js.find("\"tip_depth_max_m\": null"), std::string::npos) << js;
  fs::remove(out);
  fs::remove(out.string() + ".json");
}

// The mistakes of a user's first import, each fed on purpose: exit 2, one line naming the file and
// the key or column, nothing written.
TEST_F(ImportSequence, RefusesMisspeltKeysColumnsAndSizesBeforeWriting) {
  write("typo.yaml",
        "K: [[30, 0, 16], [0, 30, 12], [0, 0, 1]]\ndistortion: [0.01, 0, 0, 0, 0]\n"
        "T_ee_cam: [[1,0,0,0],[0,1,0,0],[0,0,1,0.3],[0,0,0,1]]\n");
  expect_refused(cmd(p("poses.csv"), p("typo.yaml")),
                 p("typo.yaml") + ":2: unknown key 'distortion'; did you mean 'dist'?");
  write("big.yaml",
        "K: [[30, 0, 16], [0, 30, 12], [0, 0, 1]]\nimage_size: [640, 480]\n"
        "T_ee_cam: [[1,0,0,0],[0,1,0,0],[0,0,1,0.3],[0,0,0,1]]\n");
  expect_refused(cmd(p("poses.csv"), p("big.yaml")),
                 p("big.yaml") + ": image_size 640x480 does not match the frames (32x24 in");
  write("cols.csv",
        "t,x,y,z,qx,qy,qz,w\n0,0.1,0,0.3,0,0,0,1\n0.1,0.1,0,0.3,0,0,0,1\n"
        "0.2,0.1,0,0.3,0,0,0,1\n");
  expect_refused(cmd(p("cols.csv"), p("calib.yaml")),
                 p("cols.csv") + ":1: pose header: unknown column 'w' (did you mean 'qw'?)");
  write("import.yaml", "images: img\npose: poses.csv\n");
  expect_refused(cmd(p("poses.csv"), p("calib.yaml")) + " --config " + p("import.yaml"),
                 p("import.yaml") + ":2: unknown key 'pose'; did you mean 'poses' (--poses)?");
  expect_refused("import_sequence --images " + p("img") + " --poses " + p("poses.csv") +
                     " --calib " + p("calib.yaml") + " --out " + p("nodir/out.h5"),
                 "--out " + p("nodir/out.h5") + ": no such folder");
  // A frame that fails to decode half way: the partial file is removed.
  fs::create_directories(dir_ / "img_bad");
  for (int i : {0, 2})
    cv::imwrite((dir_ / "img_bad" / ("f" + std::to_string(i) + ".png")).string(),
                cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  write("img_bad/f1.png", "not a png");
  expect_refused(cmd(p("poses.csv"), p("calib.yaml"), "--images " + p("img_bad")),
                 p("img_bad/f1.png") + ": cannot decode image");
  // The calibration's own size passes.
  write("sized.yaml",
        "K: [[30, 0, 16], [0, 30, 12], [0, 0, 1]]\nimage_size: [32, 24]\n"
        "T_ee_cam: [[1,0,0,0],[0,1,0,0],[0,0,1,0.3],[0,0,0,1]]\n");
  EXPECT_EQ(run(cmd(p("poses.csv"), p("sized.yaml"))).code, 0);
  EXPECT_EQ(outputs(), std::vector<std::string>{"out.h5"});
}

// Columns by header name: a file in another column order imports the same poses.
TEST_F(ImportSequence, PoseColumnsAreReadByHeaderName) {
  write("shuffled.csv",
        "qw,z,t,qx,x,qy,y,qz\n1,0.3,0,0,0.1,0,0,0\n1,0.3,0.1,0,0.101,0,0,0\n"
        "0.7071068,0.3,0.2,0,0.102,0,0,0.7071068\n");
  ASSERT_EQ(run(cmd(p("shuffled.csv"), p("calib.yaml"))).code, 0);
  lapfov::data::SequenceFile f(p("out.h5"));
  const auto fr = f.read_frame(f.names()[0], 2);
  EXPECT_DOUBLE_EQ(fr.timestamp_s, 0.2);
  EXPECT_DOUBLE_EQ(fr.T_base_ee(0, 3), 0.102);
  EXPECT_DOUBLE_EQ(fr.T_base_ee(2, 3), 0.3);
  EXPECT_NEAR(fr.T_base_ee(1, 0), 1.0, 1e-6);  // 90 deg about z
}

// Paths in a config file are relative to its folder, so it runs from any folder.
TEST_F(ImportSequence, ConfigPathsResolveAgainstTheConfigFolderFromAnyFolder) {
  fs::create_directories(dir_ / "cfg");
  fs::create_directories(dir_ / "elsewhere");
  write("cfg/import.yaml",
        "images: ../img\nposes: ../poses.csv\ncalib: ../calib.yaml\nout: ../out.h5\n"
        "name: from_config\n");
  const ToolRun r = run("import_sequence --config ../cfg/import.yaml", dir_ / "elsewhere");
  ASSERT_EQ(r.code, 0) << r.output;
  lapfov::data::SequenceFile f(p("out.h5"));
  EXPECT_EQ(f.names(), std::vector<std::string>{"from_config"});
  EXPECT_TRUE(fs::is_empty(dir_ / "elsewhere"));
}

// The examples of docs/formats.md import as they stand.
TEST_F(ImportSequence, FormatsDocExamplesImport) {
  std::ifstream doc(std::string(LAPFOV_SOURCE_DIR) + "/docs/formats.md");
  ASSERT_TRUE(doc) << "docs/formats.md";
  std::map<std::string, std::string> examples;  // "<!-- file: NAME -->" then a fenced block
  std::string line, name, body;
  bool in_block = false;
  while (std::getline(doc, line)) {
    if (line.rfind("<!-- file: ", 0) == 0) {
      name = line.substr(11, line.find(" -->") - 11);
    } else if (line.rfind("```", 0) == 0) {
      if (in_block && !name.empty()) examples[name] = body;
      if (in_block) name.clear();
      in_block = !in_block;
      body.clear();
    } else if (in_block) {
      body += line + "\n";
    }
  }
  ASSERT_EQ(examples.count("poses.csv"), 1u);
  ASSERT_EQ(examples.count("calib.yaml"), 1u);
  write("doc_poses.csv", examples["poses.csv"]);
  write("doc_calib.yaml", examples["calib.yaml"]);
  fs::create_directories(dir_ / "doc_frames");
  for (int i = 0; i < 3; ++i)  // the example's image_size
    cv::imwrite((dir_ / "doc_frames" / ("f" + std::to_string(i) + ".png")).string(),
                cv::Mat(256, 320, CV_8UC3, cv::Scalar(0, 0, 0)));
  const ToolRun r =
      run(cmd(p("doc_poses.csv"), p("doc_calib.yaml"), "--images " + p("doc_frames")));
  ASSERT_EQ(r.code, 0) << r.output;
  lapfov::data::SequenceFile f(p("out.h5"));
  const auto& m = f.meta(f.names()[0]);
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_DOUBLE_EQ(m.K(0, 0), 300.0);
  EXPECT_EQ(m.dist.size(), 5u);
  EXPECT_DOUBLE_EQ(m.T_ee_cam(2, 3), 0.30);
  EXPECT_DOUBLE_EQ(f.read_frame(m.name, 2).T_base_ee(0, 3), 0.402);
}

#ifdef LAPFOV_TEST_DEPLOY
// The shipped configs/deploy_udp.yaml as a user runs it from another folder: its input is found
// beside the config (../data/phantom_test.h5, the README makes it), the default models in the
// data folder (the repository), and --out in the current folder.
TEST(DeployConfig, UdpConfigRunsFromAnyFolder) {
  const fs::path dir = lapfov::testing::per_test_dir("lapfov_deploy_cfg_");
  fs::create_directories(dir / "cfg");
  fs::create_directories(dir / "elsewhere");
  fs::copy_file(std::string(LAPFOV_SOURCE_DIR) + "/configs/deploy_udp.yaml",
                dir / "cfg" / "deploy_udp.yaml");
  ASSERT_EQ(run("synth_phantom sequences --out " + (dir / "data" / "phantom_test.h5").string() +
                " --num-sequences 1 --frames 6 --seed 7")
                .code,
            0);
  const ToolRun r =
      run("deploy --config ../cfg/deploy_udp.yaml --quiet --out run", dir / "elsewhere");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream report(dir / "elsewhere" / "run" / "report.json");
  ASSERT_TRUE(report) << "report.json in the current folder's run/";
  std::stringstream ss;
  ss << report.rdbuf();
  // The default models came from the data folder: the report names them there.
  EXPECT_NE(ss.str().find(std::string(LAPFOV_SOURCE_DIR) + "/weights/seg_phantom.pt"),
            std::string::npos)
      << ss.str().substr(0, 2000);
  // Without the recording beside the config: refused by its resolved path, exit 2.
  fs::remove(dir / "data" / "phantom_test.h5");
  const ToolRun missing =
      run("deploy --config ../cfg/deploy_udp.yaml --quiet --out run2", dir / "elsewhere");
  EXPECT_EQ(missing.code, 2) << missing.output;
  EXPECT_NE(missing.output.find("--input ../data/phantom_test.h5: no such file or folder"),
            std::string::npos)
      << missing.output;
  fs::remove_all(dir);
}
#endif
