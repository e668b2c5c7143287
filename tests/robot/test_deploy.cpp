// deploy end to end: the closed loop on the rendered phantom with ground-truth perception (no
// trained weights needed), and one-line errors with a non-zero exit on bad input.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/fake_ur_controller.hpp"
#include "common/run_tool.hpp"
#include "lapfov/control/safety.hpp"
#include "lapfov/core/camera.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/heatmap_io.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/robot/udp_bridge.hpp"
#include "lapfov/robot/ur_realtime.hpp"

namespace fs = std::filesystem;

namespace {
const std::string kDeploy = std::string(LAPFOV_BIN_DIR) + "/deploy";

using Result = lapfov::testing::ToolRun;

Result run(const std::string& args) {
  const fs::path log = lapfov::testing::process_temp_dir() / "lapfov_test_deploy_output.txt";
  return lapfov::testing::run_command(kDeploy + " --quiet " + args, log,
                                      lapfov::testing::Capture::kStdoutAndStderr);
}

// deploy with `args` while `listener` receives from it: the listener is told to stop (`done`) and
// joined once deploy has exited, however the run ends (its start-up may take seconds on a
// loaded machine, so the listener waits for the exit, not for a timeout).
Result run_beside(std::thread& listener, std::atomic<bool>& done, const std::string& args) {
  const lapfov::testing::ScopeExit stop([&] {
    done = true;
    listener.join();
  });
  return run(args);
}

fs::path out_dir(const std::string& name) {
  const fs::path p = lapfov::testing::process_temp_dir() / ("lapfov_test_deploy_" + name);
  fs::remove_all(p);
  return p;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// The per-frame log's column `name`, one value per row.
std::vector<double> frame_log_column(const fs::path& csv, const std::string& name) {
  std::ifstream in(csv);
  std::string line, cell;
  std::getline(in, line);
  std::stringstream header(line);
  int col = -1;
  for (int i = 0; std::getline(header, cell, ','); ++i)
    if (cell == name) col = i;
  std::vector<double> v;
  if (col < 0) return v;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    for (int i = 0; std::getline(row, cell, ','); ++i)
      if (i == col) v.push_back(std::stod(cell));
  }
  return v;
}
}  // namespace

TEST(Deploy, ClosedLoopWithGroundTruthPerceptionConvergesAndHoldsTheRcm) {
  const fs::path dir = out_dir("gt");
  const fs::path video = dir / "annotated.avi";
  fs::create_directories(dir);
  // The simulated clock: the run is the same on any machine, however loaded.
  const Result r =
      run("--perception gt --motion static --duration 12 --camera-rate 15 --clock " +
          std::string("simulated --out ") + dir.string() + " --video " + video.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  RecordProperty("final_error_px", std::to_string(s["final_error_px"].get<double>()));
  RecordProperty("final_depth_m", std::to_string(s["final_depth_m"].get<double>()));
  RecordProperty("max_rcm_error_m", std::to_string(s["max_rcm_error_m"].get<double>()));
  RecordProperty("perception_rate_hz", std::to_string(s["perception"]["rate_hz"].get<double>()));
  // The tool is still: the measured tip reaches the target, the true depth the band, the RCM
  // stays on the trocar, and perception took every frame of the 15 Hz camera.
  EXPECT_LT(s["final_measured_error_px"].get<double>(), 5.0);
  EXPECT_LT(s["final_error_px"].get<double>(), 10.0);  // truth point vs mask centroid bias
  EXPECT_GE(s["final_depth_m"].get<double>(), 0.08);
  EXPECT_LE(s["final_depth_m"].get<double>(), 0.12);
  EXPECT_LT(s["max_rcm_error_m"].get<double>(), 1e-3);
  EXPECT_EQ(s["safety"]["fault"].get<std::string>(), "none");
  EXPECT_EQ(s["clock"].get<std::string>(), "simulated");
  EXPECT_EQ(s["perception"]["frames_processed"].get<long>(), 12 * 15);
  EXPECT_EQ(s["perception"]["camera_frames"].get<long>(), 12 * 15);
  EXPECT_EQ(s["perception"]["dropped_frames"].get<long>(), 0);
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
    EXPECT_FALSE(fs::exists(dir)) << "a refused run created its output folder";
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
        "--source video --input x.mp4 --backend urscript", "--config /nonexistent.yaml",
        "--source camera", "--source camera --input 0 --backend urscript",
        "--source camera --input 0 --time-scale 0.5", "--backend urscript --inject link-drop@1",
        "--duration 0.001", "--target-px 400 100", "--target-px 10 -3"}) {
    const Result r = run(std::string(args) + " --out " + dir.string());
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_EQ(lines(r.output), 1) << args << ": " << r.output;
  }
  const Result off = run("--target-px 400 100 --out " + dir.string());
  EXPECT_NE(off.output.find("--target-px 400 100 lies outside the 320x256 image"),
            std::string::npos)
      << off.output;
}

TEST(Deploy, HeatmapTargetsComeFromTheViewGenerator) {
  // A heatmap with one clear mode at (0.30 w, 0.40 h) of the 320 x 256 camera image.
  const fs::path dir = out_dir("heatmap");
  fs::create_directories(dir);
  lapfov::data::HeatmapFile hf;
  hf.image_width = 320;
  hf.image_height = 256;
  hf.heatmap.create(256, 320, CV_32FC1);
  const double u0 = 0.30 * 320, v0 = 0.40 * 256, sigma = 25.0;
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 320; ++c)
      hf.heatmap.at<float>(r, c) = static_cast<float>(
          std::exp(-((c - u0) * (c - u0) + (r - v0) * (r - v0)) / (2 * sigma * sigma)));
  hf.heatmap /= hf.heatmap.at<float>(static_cast<int>(v0), static_cast<int>(u0));
  cv::min(hf.heatmap, 1.0, hf.heatmap);
  hf.tip_histogram = cv::Mat::zeros(16, 16, CV_64FC1);
  hf.sources = {"synthetic"};
  const fs::path h5 = dir / "heatmap.h5";
  lapfov::data::write_heatmap_file(h5.string(), hf);
  const Result r =
      run("--perception gt --motion static --duration 10 --clock simulated --heatmap " +
          h5.string() + " --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_NE(s["target"].get<std::string>().find("view generator"), std::string::npos);
  EXPECT_GE(s["perception"]["new_targets"].get<long>(), 1);
  // The tip was servoed onto the chosen target, and that target lies in the mode's region.
  EXPECT_LT(s["final_measured_error_px"].get<double>(), 5.0);
  std::ifstream csv(dir / "deploy_log.csv");
  std::string header, line, last;
  std::getline(csv, header);
  while (std::getline(csv, line)) last = line;
  auto column = [&](const std::string& name) {
    int idx = 0;
    std::size_t pos = 0;
    while (header.compare(pos, name.size() + 1, name + ",") != 0) {
      pos = header.find(',', pos) + 1;
      ++idx;
    }
    std::size_t p = 0;
    for (int i = 0; i < idx; ++i) p = last.find(',', p) + 1;
    return std::stod(last.substr(p));
  };
  const double tu = column("target_tip_u"), tv = column("target_tip_v");
  RecordProperty("final_target_px", std::to_string(tu) + " " + std::to_string(tv));
  EXPECT_LT(std::hypot(tu - u0, tv - v0), 2.5 * sigma) << tu << " " << tv;
}

TEST(Deploy, UdpBackendStreamsValidTipPacketsToTheController) {
  // A stand-in for the paper's ROS-side controller on loopback.
  lapfov::robot::UdpReceiver rx("127.0.0.1", 0);
  const fs::path dir = out_dir("udp");
  long good = 0, valid_tip = 0;
  std::uint32_t last_seq = 0;
  bool increasing = true;
  std::atomic<bool> done{false};
  std::thread listener([&] {
    lapfov::robot::TipPacket p;
    for (;;) {
      const auto st = rx.receive(p, 0.5);
      if (st == lapfov::robot::PacketStatus::kTimeout && done) break;
      if (st != lapfov::robot::PacketStatus::kOk) continue;
      ++good;
      valid_tip += (p.status & lapfov::robot::kTipValid) != 0;
      increasing = increasing && p.sequence > last_seq;
      last_seq = p.sequence;
      if (p.stamp_s > 2.5) break;
    }
  });
  const Result r =
      run_beside(listener, done,
                 "--perception gt --backend udp --udp-port " + std::to_string(rx.port()) +
                     " --duration 3 --camera-rate 15 --clock simulated --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  // One packet per processed frame, none lost on loopback: the listener counts every frame the
  // perception log stamps at <= 2.5 s, plus the first one after (it stops there). On the
  // simulated clock that is every frame of the 15 Hz camera up to 2.5 s: 0 .. 37.
  long expected = 0;
  bool later_frame = false;
  {
    std::ifstream plog(dir / "perception_log.csv");
    std::string line;
    std::getline(plog, line);  // header: t_capture_s first
    while (std::getline(plog, line)) {
      const double t = std::stod(line.substr(0, line.find(',')));
      if (t <= 2.5)
        ++expected;
      else
        later_frame = true;
    }
  }
  EXPECT_EQ(expected, 38);
  EXPECT_TRUE(later_frame);
  EXPECT_EQ(good, expected + (later_frame ? 1 : 0));
  EXPECT_EQ(valid_tip, good);
  EXPECT_TRUE(increasing);
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_EQ(s["backend"].get<std::string>(), "dry");  // what ran: no robot driven here
  EXPECT_EQ(s["backend_requested"].get<std::string>(), "udp");
  EXPECT_TRUE(s["dry_run"].get<bool>());
  EXPECT_NE(s["closed_loop"].get<std::string>().find("not applicable"), std::string::npos);
  EXPECT_GE(s["perception"]["udp_sent"].get<long>(), good);
}

// --inject udp-burst: before every tip packet the link carries nine malformed datagrams. The
// receiver refuses each and counts its reason; every valid packet still arrives, in order; deploy
// itself (which receives nothing) runs to the end and reports what it sent.
TEST(Deploy, UdpBurstOfMalformedDatagramsIsRefusedAndValidPacketsStillArrive) {
  using lapfov::robot::PacketStatus;
  lapfov::robot::UdpReceiver rx("127.0.0.1", 0);
  const fs::path dir = out_dir("udp_burst");
  std::atomic<bool> done{false};
  long good = 0;
  bool increasing = true;
  std::thread listener([&] {
    lapfov::robot::TipPacket p;
    std::uint32_t last_seq = 0;
    for (;;) {
      const auto st = rx.receive(p, 0.5);
      if (st == PacketStatus::kTimeout && done) break;
      if (st != PacketStatus::kOk) continue;
      increasing = increasing && (good == 0 || p.sequence > last_seq);
      last_seq = p.sequence;
      ++good;
    }
  });
  const Result r = run_beside(
      listener, done,
      "--perception gt --backend udp --udp-port " + std::to_string(rx.port()) +
          " --duration 2 --camera-rate 15 --inject udp-burst@0.5:1 --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "report.json");
  const nlohmann::json s = nlohmann::json::parse(in)["perception"];
  const long sent = s["udp_sent"].get<long>(), malformed = s["udp_malformed"].get<long>();
  EXPECT_EQ(good, sent);
  EXPECT_TRUE(increasing);
  ASSERT_GT(malformed, 0);
  ASSERT_EQ(malformed % 9, 0);  // whole bursts, one per packet in the fault's second
  const long bursts = malformed / 9;
  EXPECT_LT(bursts, sent);  // packets outside the fault came alone
  EXPECT_EQ(rx.rejected(PacketStatus::kTruncated), 2 * bursts);
  EXPECT_EQ(rx.rejected(PacketStatus::kBadLength), 3 * bursts);
  for (const PacketStatus st : {PacketStatus::kBadMagic, PacketStatus::kBadChecksum,
                                PacketStatus::kBadVersion, PacketStatus::kNonFinite})
    EXPECT_EQ(rx.rejected(st), bursts) << lapfov::robot::to_string(st);
}

// A recording found malformed part way (here a folder whose third image has another size) ends
// the run as bad input: exit 2 with one line naming the file, and the frames before it logged
// and reported.
TEST(Deploy, InputFoundMalformedPartWayExits2WithTheLogsKept) {
  const fs::path dir = out_dir("midway");
  const fs::path frames = dir / "frames";
  fs::create_directories(frames);
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(cv::imwrite(
        (frames / ("f" + std::to_string(i) + ".png")).string(),
        cv::Mat(i < 2 ? cv::Size(64, 48) : cv::Size(80, 60), CV_8UC3, cv::Scalar(90, 60, 50))));
  const Result r = run("--source folder --input " + frames.string() + " --clock simulated --out " +
                       (dir / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find("f2.png"), std::string::npos) << r.output;
  const auto s = nlohmann::json::parse(std::ifstream(dir / "out" / "report.json"));
  EXPECT_NE(s["failure"].get<std::string>().find("f2.png"), std::string::npos) << s.dump(1);
  EXPECT_EQ(s["perception"]["frames_processed"].get<long>(), 2);
  EXPECT_TRUE(fs::exists(dir / "out" / "deploy_log.csv"));
}

TEST(Deploy, Hdf5ReplayRunsDryOnTheLoggedPosesWithGroundTruth) {
  // 20 frames at 10 Hz: a 6x6 px tip square moving right, GT depth 0.12 m, logged poses.
  const fs::path dir = out_dir("hdf5");
  fs::create_directories(dir);
  const fs::path h5 = dir / "seq.h5";
  {
    lapfov::data::SequenceWriter w(h5.string());
    lapfov::data::SequenceMeta meta;
    meta.name = "replay";
    meta.num_frames = 20;
    meta.width = 80;
    meta.height = 64;
    meta.K << 60, 0, 39.5, 0, 60, 31.5, 0, 0, 1;
    meta.T_ee_cam(2, 3) = 0.3;
    meta.has_depth = meta.has_tip_mask = meta.has_tool_mask = true;
    w.begin_sequence(meta);
    for (int i = 0; i < 20; ++i) {
      lapfov::data::Frame f;
      f.image = cv::Mat(64, 80, CV_8UC3, cv::Scalar(90, 40, 40));
      f.tip_mask = cv::Mat::zeros(64, 80, CV_8UC1);
      f.tool_mask = cv::Mat::zeros(64, 80, CV_8UC1);
      f.depth = cv::Mat(64, 80, CV_32FC1, cv::Scalar(0.15f));
      const cv::Rect tip(20 + i, 30, 6, 6);
      f.tip_mask(tip).setTo(255);
      f.tool_mask(tip).setTo(255);
      f.depth(tip).setTo(0.12f);
      f.T_base_ee(0, 3) = 0.4 + 0.001 * i;
      f.T_base_ee(2, 3) = 0.3;
      f.timestamp_s = 0.1 * i;
      w.append(f);
    }
    w.end_sequence();
    w.close();
  }
  const Result r = run("--source hdf5 --input " + h5.string() +
                       " --perception gt --clock simulated --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_EQ(s["backend"].get<std::string>(), "dry");
  EXPECT_EQ(s["stop_reason"].get<std::string>(), "end of recording");
  EXPECT_EQ(s["perception"]["frames_processed"].get<long>(), 20);  // every frame
  EXPECT_EQ(s["perception"]["dropped_frames"].get<long>(), 0);
  EXPECT_NEAR(s["camera_rate_hz"].get<double>(), 10.0, 1e-6);
  EXPECT_EQ(s["perception"]["tip_error_vs_gt_mask_px_p95"].get<double>(), 0.0);
  EXPECT_NEAR(s["final_depth_m"].get<double>(), 0.12, 1e-6);
  // Last measured tip the servo used: frame 18's square (x 38..43, y 30..35), since each frame
  // takes effect when the next is taken and the recording ends as frame 20 is asked for.
  EXPECT_NEAR(s["final_measured_error_px"].get<double>(), std::hypot(39.5 - 40.5, 31.5 - 32.5),
              1e-9);
}

TEST(Deploy, UrScriptBackendClosesTheLoopAgainstAFakeController) {
  // A stand-in for a UR controller on loopback (tests/common/fake_ur_controller.hpp).
  lapfov::testing::FakeUrController controller;
  ASSERT_TRUE(controller.listening());
  const int port = controller.port();
  const fs::path dir = out_dir("urscript");
  const Result r = run("--backend urscript --ur-port " + std::to_string(port) +
                       " --perception gt --motion static --duration 10 --out " + dir.string());
  controller.stop();
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "report.json");
  const auto s = nlohmann::json::parse(in);
  RecordProperty("final_measured_error_px",
                 std::to_string(s["final_measured_error_px"].get<double>()));
  EXPECT_EQ(s["backend"].get<std::string>(), "urscript");
  // The arm's clock runs in wall time: what is checked are counts and ratios, not rates. Every
  // tick that had the arm's state sent its speedl line (the fake controller may not read the
  // last few before it stops), and the stop followed.
  const long ticks = s["control"]["ticks"].get<long>();
  const long commanded = ticks - s["control"]["backend_errors"].get<long>();
  EXPECT_EQ(ticks, 1250);  // 10 s of 8 ms ticks, whatever the load
  EXPECT_GE(controller.speedl_lines(), commanded - 5);
  EXPECT_LE(controller.speedl_lines(), commanded);
  EXPECT_TRUE(controller.got_stop());
  // The loop closed through the UR link: the measured error fell to a quarter of its first value
  // (on the simulated clock the same loop converges to < 5 px in 2.5 s of its 10, see
  // Deploy.ClosedLoopWithGroundTruthPerceptionConvergesAndHoldsTheRcm).
  const auto tip_u = frame_log_column(dir / "deploy_log.csv", "measured_tip_u");
  const auto tip_v = frame_log_column(dir / "deploy_log.csv", "measured_tip_v");
  const auto target_u = frame_log_column(dir / "deploy_log.csv", "target_tip_u");
  const auto target_v = frame_log_column(dir / "deploy_log.csv", "target_tip_v");
  const auto frame = frame_log_column(dir / "deploy_log.csv", "frame");
  ASSERT_EQ(frame.size(), tip_u.size());
  double first = NAN;
  for (std::size_t k = 0; k < frame.size() && std::isnan(first); ++k)
    if (frame[k] > 0) first = std::hypot(tip_u[k] - target_u[k], tip_v[k] - target_v[k]);
  ASSERT_GT(first, 20.0);  // the start view is off target
  EXPECT_LT(s["final_measured_error_px"].get<double>(), 0.25 * first);
  EXPECT_LT(s["max_rcm_error_m"].get<double>(), 1e-3);
  EXPECT_EQ(s["safety"]["fault"].get<std::string>(), "none");
}

// A live camera: GStreamer's test source (gstreamer1.0-plugins-base) through data::open_camera.
// The run is dry (nothing drives a robot) and lasts --duration s of wall time; each frame's
// capture stamp (host monotonic) and camera index go into the per-frame log. The phantom-trained
// models find no tip in the test pattern: what is checked is the plumbing, not tips.
namespace {

std::string camera_pipeline(int num_buffers) {
  return "videotestsrc is-live=true pattern=ball num-buffers=" + std::to_string(num_buffers) +
         " ! video/x-raw,width=320,height=256,framerate=30/1 ! videoconvert ! appsink";
}

// Empty if the pipeline opens here, else why not (as test_frame_source.cpp decides).
std::string camera_unavailable() {
  try {
    lapfov::data::open_camera(camera_pipeline(30));
    return "";
  } catch (const lapfov::data::DataError& e) {
    return e.what();
  }
}

// deploy on the test pipeline with `num_buffers` frames for `duration_s`, the shipped phantom
// models, into `dir`; its report.json.
nlohmann::json run_camera(int num_buffers, double duration_s, const fs::path& dir, Result& r) {
  const std::string w = std::string(LAPFOV_SOURCE_DIR) + "/weights/";
  r = run("--source camera --input '" + camera_pipeline(num_buffers) +
          "' --perception models --seg-model " + w + "seg_phantom.pt --depth-model " + w +
          "robodepth_phantom.pt --duration " + std::to_string(duration_s) + " --out " +
          dir.string());
  std::ifstream in(dir / "report.json");
  return r.code == 0 ? nlohmann::json::parse(in) : nlohmann::json();
}

// Skipped, with the reason, where the test pipeline cannot be opened.
class DeployLiveCamera : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string why = camera_unavailable();
    if (!why.empty()) GTEST_SKIP() << "no GStreamer test pipeline here: " << why;
  }
};

}  // namespace

TEST_F(DeployLiveCamera, RunsDryForTheDurationWithStampedFrames) {
  const fs::path dir = out_dir("camera");
  Result r;
  // 600 buffers at 30 Hz outlast the 3 s run: it ends by its duration.
  const auto s = run_camera(600, 3.0, dir, r);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(s["source"].get<std::string>(), "camera");
  EXPECT_EQ(s["backend"].get<std::string>(), "dry");  // no robot command sent anywhere
  EXPECT_TRUE(s["dry_run"].get<bool>());
  EXPECT_NE(s["closed_loop"].get<std::string>().find("not applicable"), std::string::npos);
  EXPECT_EQ(s["stop_reason"].get<std::string>(), "duration");
  EXPECT_NEAR(s["duration_s"].get<double>(), 3.0, 0.01);
  const long processed = s["perception"]["frames_processed"].get<long>();
  const long captured = s["perception"]["camera_frames"].get<long>();
  const long dropped = s["perception"]["dropped_frames"].get<long>();
  EXPECT_GT(processed, 0);
  EXPECT_EQ(s["perception"]["camera_errors"].get<long>(), 0);
  // Every frame the camera captured up to the last one grabbed was grabbed or dropped.
  EXPECT_EQ(captured, processed + dropped);
  const auto stamps = frame_log_column(dir / "perception_log.csv", "host_stamp_s");
  const auto index = frame_log_column(dir / "perception_log.csv", "source_frame");
  ASSERT_EQ(static_cast<long>(stamps.size()), processed);
  ASSERT_EQ(index.size(), stamps.size());
  for (std::size_t i = 1; i < stamps.size(); ++i) {
    EXPECT_GT(stamps[i], stamps[i - 1]) << "frame " << i;
    EXPECT_GT(index[i], index[i - 1]) << "frame " << i;
  }
  // The stamps span the run's wall time, not more.
  EXPECT_LT(stamps.back() - stamps.front(), s["wall_time_s"].get<double>());
  std::ifstream md(dir / "report.md");
  const std::string report((std::istreambuf_iterator<char>(md)), {});
  EXPECT_NE(report.find("Live camera, dry run"), std::string::npos) << report;
}

TEST_F(DeployLiveCamera, DrivesAUrArmWithACalibrationThroughTheSafetyLimiter) {
  lapfov::testing::FakeUrController controller;
  ASSERT_TRUE(controller.listening());
  const fs::path dir = out_dir("camera_ur");
  fs::create_directories(dir);
  // A 320x256, 70 deg camera at the tip of a 0.30 m scope on the flange's z axis, in the file
  // calibrate_hand_eye writes.
  const auto cam = lapfov::core::PinholeCamera::from_hfov(320, 256, 70.0 * M_PI / 180.0);
  Eigen::Matrix4d T_ee_cam = Eigen::Matrix4d::Identity();
  T_ee_cam(2, 3) = 0.30;
  lapfov::data::write_calibration_yaml((dir / "calib.yaml").string(),
                                       {cam, T_ee_cam, nullptr, nullptr, {}});
  const std::string w = std::string(LAPFOV_SOURCE_DIR) + "/weights/";
  const Result r = run("--source camera --input '" + camera_pipeline(600) +
                       "' --perception models --seg-model " + w + "seg_phantom.pt --depth-model " +
                       w + "robodepth_phantom.pt --backend urscript --ur-port " +
                       std::to_string(controller.port()) + " --calibration " +
                       (dir / "calib.yaml").string() + " --duration 3 --out " + dir.string());
  controller.stop();
  ASSERT_EQ(r.code, 0) << r.output;
  const auto s = nlohmann::json::parse(std::ifstream(dir / "report.json"));
  EXPECT_EQ(s["backend"].get<std::string>(), "urscript");
  EXPECT_FALSE(s["dry_run"].get<bool>());
  EXPECT_EQ(s["closed_loop"].get<std::string>(), "yes");
  EXPECT_GT(s["perception"]["frames_processed"].get<long>(), 0);
  const long commanded =
      s["control"]["ticks"].get<long>() - s["control"]["backend_errors"].get<long>();
  EXPECT_GE(controller.speedl_lines(), commanded - 5);  // every commanded tick reached the arm
  EXPECT_LE(controller.speedl_lines(), commanded);
  EXPECT_TRUE(controller.got_stop());
  EXPECT_LT(s["max_rcm_error_m"].get<double>(), 3e-3);  // the limiter's RCM stop never fired
  // Whatever the models make of the test pattern, no command broke the speed limit.
  const auto vx = frame_log_column(dir / "deploy_log.csv", "cmd_vx");
  const auto vy = frame_log_column(dir / "deploy_log.csv", "cmd_vy");
  const auto vz = frame_log_column(dir / "deploy_log.csv", "cmd_vz");
  ASSERT_FALSE(vx.empty());
  ASSERT_EQ(vx.size(), vy.size());
  ASSERT_EQ(vx.size(), vz.size());
  double fastest = 0;
  for (std::size_t i = 0; i < vx.size(); ++i)
    fastest = std::max(fastest, std::sqrt(vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]));
  EXPECT_LE(fastest, lapfov::control::SafetyLimits{}.max_linear_speed_mps + 1e-9);
}

TEST_F(DeployLiveCamera, EndOfStreamEndsTheRunWithALine) {
  const fs::path dir = out_dir("camera_eos");
  Result r;
  // 45 buffers (1.5 s) then the end of the stream, long before --duration 30.
  const auto s = run_camera(45, 30.0, dir, r);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("deploy: camera stream ended"), std::string::npos) << r.output;
  EXPECT_EQ(s["stop_reason"].get<std::string>(), "camera stream ended");
  EXPECT_LT(s["duration_s"].get<double>(), 30.0);
  EXPECT_LE(s["perception"]["camera_frames"].get<long>(), 45);
}
