// build_heatmap end to end on synthetic videos whose tip positions are drawn from a known density:
// the built heatmap's peak must lie within 3% of the image diagonal of the true mode and correlate
// >= 0.9 with the true density; two partial half-runs merged must equal one full run; bad input
// must fail with one clear line.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include <torch/torch.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/run_tool.hpp"
#include "common/seg_model_card.hpp"
#include "known_mixture.hpp"
#include "lapfov/data/heatmap_io.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/model_io.hpp"
#include "lapfov/planning/heatmap.hpp"

namespace fs = std::filesystem;
using namespace lapfov;

namespace {

// A stand-in segmenter: "tip" = strongly red pixels. Exported like the real ones (TorchScript +
// card), so the tool runs its real loading and inference path.
struct RedTipImpl : torch::nn::Module {
  torch::Tensor gain;
  RedTipImpl() { gain = register_buffer("gain", torch::full({1}, 40.0f)); }
  torch::Tensor forward(const torch::Tensor& x) {
    const torch::Tensor red = x.select(1, 0) - 0.5 * (x.select(1, 1) + x.select(1, 2)) - 0.35;
    const torch::Tensor l1 = (red * gain).unsqueeze(1);
    return torch::cat({-l1, l1}, 1);
  }
};
TORCH_MODULE(RedTip);

using planning::testing::Component;
using planning::testing::mixture_map;

const Component kMix[] = {{0.6, 0.38, 0.60, 0.10, 0.08}, {0.4, 0.68, 0.36, 0.07, 0.09}};

class BuildHeatmap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test case as its own process, in parallel.
    dir_ = lapfov::testing::process_temp_dir() / "lapfov_test_build_heatmap";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    torch::manual_seed(0);
    RedTip net;
    net->eval();
    const auto example = torch::rand({1, 3, 64, 80});
    auto jm = perception::trace_to_torchscript(
        *net, "RedTip", example, [&](const torch::Tensor& x) { return net->forward(x); });
    model_ = (dir_ / "redtip.pt").string();
    jm.save(model_);
    perception::testing::write_segmentation_card(model_, "red-threshold (test stand-in)", 64, 80);
    // Two half "procedures" at different resolutions (same 4:3 framing), tips i.i.d. from kMix.
    std::mt19937 rng(5);
    write_video(dir_ / "half_a.avi", {320, 240}, 200, rng);
    write_video(dir_ / "half_b.avi", {384, 288}, 200, rng);
    write_video(dir_ / "no_tool.avi", {160, 120}, 10, rng, /*with_tip=*/false);
  }
  // LAPFOV_KEEP_TEST_OUTPUT=1 keeps the videos and heatmaps (docs/figures/heatmap_synthetic.png).
  static void TearDownTestSuite() {
    if (!std::getenv("LAPFOV_KEEP_TEST_OUTPUT")) fs::remove_all(dir_);
  }

  // One full run over both halves, shared by the tests that need it.
  static int full_run() {
    if (full_rc_ < 0)
      full_rc_ = tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") + " " +
                      path("half_b.avi") + " --max-jump 0 --size 320x240 --out " + path("full.h5"));
    return full_rc_;
  }

  static void write_video(const fs::path& p, cv::Size s, int n, std::mt19937& rng,
                          bool with_tip = true) {
    cv::VideoWriter w(p.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, s);
    ASSERT_TRUE(w.isOpened());
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    std::normal_distribution<double> n01(0.0, 1.0);
    for (int i = 0; i < n; ++i) {
      cv::Mat bgr(s, CV_8UC3);
      for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x)
          bgr.at<cv::Vec3b>(y, x) =
              cv::Vec3b(static_cast<uchar>(90 + 30 * std::sin(x * 0.04 + i)),
                        static_cast<uchar>(110 + 20 * std::cos(y * 0.05)), static_cast<uchar>(120));
      if (with_tip) {
        const Component& c = uni(rng) < kMix[0].w ? kMix[0] : kMix[1];
        const double u = std::clamp(c.mu_u + c.s_u * n01(rng), 0.02, 0.98);
        const double v = std::clamp(c.mu_v + c.s_v * n01(rng), 0.02, 0.98);
        const cv::Point2d px = planning::denormalise_uv({u, v}, s);
        cv::circle(bgr, cv::Point(cvRound(px.x * 16), cvRound(px.y * 16)),
                   static_cast<int>(s.width * 0.015 * 16), cv::Scalar(20, 20, 235), cv::FILLED,
                   cv::LINE_AA, 4);
      }
      w.write(bgr);
    }
  }

  static int tool(const std::string& args, std::string* err = nullptr) {
    using namespace lapfov::testing;
    const ToolRun r = run_command(bin("build_heatmap " + args), dir_ / "stderr.txt");
    if (err) *err = r.output;
    return r.code;
  }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }

  static inline fs::path dir_;
  static inline std::string model_;
  static inline int full_rc_ = -1;
};

}  // namespace

TEST_F(BuildHeatmap, KnownDensityPeakAndCorrelation) {
  ASSERT_EQ(full_run(), 0);
  const data::HeatmapFile f = data::read_heatmap_file(path("full.h5"));
  ASSERT_EQ(f.heatmap.size(), cv::Size(320, 240));
  EXPECT_EQ(f.stats.frames_total, 400);
  EXPECT_GE(f.stats.detections, 396);  // every frame shows the tip
  const cv::Mat truth = mixture_map(kMix, f.heatmap.size());
  cv::Point mode, peak;
  cv::minMaxLoc(truth, nullptr, nullptr, nullptr, &mode);
  cv::minMaxLoc(f.heatmap, nullptr, nullptr, nullptr, &peak);
  const double err = cv::norm(cv::Point2d(peak - mode)) / std::hypot(320.0, 240.0);
  const double corr = planning::correlation(f.heatmap, truth);
  std::printf("400 frames: peak error %.4f of the diagonal, correlation %.4f\n", err, corr);
  EXPECT_LE(err, 0.03);
  EXPECT_GE(corr, 0.9);
  EXPECT_TRUE(fs::exists(path("full.png")));
  std::ifstream js(path("full.json"));
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j["stats"]["frames"].get<int>(), 400);
  EXPECT_EQ(j["inputs"].size(), 2u);
}

// --truth-points: annotated positions drawn from the same mixture agree with the heatmap; the
// same number of points in a corner does not; a bad point file is refused before any frame.
TEST_F(BuildHeatmap, TruthPointsScoreTheHeatmapAgainstAnnotatedPositions) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  const cv::Size s(320, 240);
  {
    std::ofstream csv(path("truth.csv"));
    csv << "# drawn from the videos' mixture\nx,frame,y\n";  // any column order
    for (int i = 0; i < 400; ++i) {
      const Component& c = uni(rng) < kMix[0].w ? kMix[0] : kMix[1];
      const cv::Point2d px =
          planning::denormalise_uv({std::clamp(c.mu_u + c.s_u * n01(rng), 0.02, 0.98),
                                    std::clamp(c.mu_v + c.s_v * n01(rng), 0.02, 0.98)},
                                   s);
      csv << px.x << "," << i << "," << px.y << "\n";
    }
    std::ofstream corner(path("corner.csv"));
    corner << "frame,x,y\n";
    for (int i = 0; i < 400; ++i) corner << i << "," << 10 + i % 7 << "," << 230 - i % 5 << "\n";
    std::ofstream bad(path("bad_truth.csv"));
    bad << "frame,u,v\n0,1,2\n";
  }
  auto truth_of = [&](const std::string& csv) {
    const std::string out = path("truth_" + csv + ".h5");
    EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") +
                   " --max-jump 0 --truth-points " + path(csv) + " --out " + out),
              0);
    std::ifstream js(path("truth_" + csv + ".json"));
    return nlohmann::json::parse(js)["truth"];
  };
  const auto same = truth_of("truth.csv");
  EXPECT_EQ(same["points"].get<double>(), 400);
  EXPECT_GE(same["correlation"].get<double>(), 0.9) << same.dump();
  EXPECT_LE(same["peak_error_diag"].get<double>(), 0.05) << same.dump();
  // Every instrument's tip: one disc per frame, so the same positions as the tracked run.
  EXPECT_EQ(
      tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") +
           " --instruments all --truth-points " + path("truth.csv") + " --out " + path("all.h5")),
      0);
  std::ifstream all_js(path("all.json"));
  const auto all = nlohmann::json::parse(all_js);
  EXPECT_GE(all["stats"]["detections"].get<int>(), 198);
  EXPECT_GE(all["truth"]["correlation"].get<double>(), 0.9) << all["truth"].dump();
  // --max-frames 50 of 200 frames: the 350 points of the frames left unread do not count.
  ASSERT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") +
                 " --max-jump 0 --max-frames 50 --truth-points " + path("truth.csv") + " --out " +
                 path("first50.h5")),
            0);
  const auto first50 = nlohmann::json::parse(std::ifstream(path("first50.json")));
  EXPECT_EQ(first50["truth"]["points"].get<double>(), 50) << first50.dump(1);
  EXPECT_EQ(first50["truth_points_unread"].get<long>(), 350);
  const auto corner = truth_of("corner.csv");
  EXPECT_LT(corner["correlation"].get<double>(), 0.2) << corner.dump();
  EXPECT_GT(corner["peak_error_diag"].get<double>(), 0.3) << corner.dump();
  std::string err;
  EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") + " --truth-points " +
                     path("bad_truth.csv") + " --out " + path("x.h5"),
                 &err),
            2);
  EXPECT_NE(err.find("bad_truth.csv:1: header must be the columns frame,x,y (any order), got 'u'"),
            std::string::npos)
      << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(path("x.h5")));
}

TEST_F(BuildHeatmap, MergingTwoHalfRunsEqualsOneFullRun) {
  const std::string common = "--seg-model " + model_ + " --max-jump 0 --size 320x240 ";
  ASSERT_EQ(tool(common + "--inputs " + path("half_a.avi") + " " + path("half_b.avi") + " --out " +
                 path("full.h5")),
            0);
  ASSERT_EQ(tool(common + "--inputs " + path("half_a.avi") + " --partial --out " + path("a.h5")),
            0);
  ASSERT_EQ(tool(common + "--inputs " + path("half_b.avi") + " --partial --out " + path("b.h5")),
            0);
  ASSERT_EQ(tool("--merge " + path("a.h5") + " " + path("b.h5") + " --size 320x240 --out " +
                 path("merged.h5")),
            0);
  const data::HeatmapFile full = data::read_heatmap_file(path("full.h5"));
  const data::HeatmapFile merged = data::read_heatmap_file(path("merged.h5"));
  EXPECT_TRUE(data::read_heatmap_file(path("a.h5")).partial);
  EXPECT_EQ(cv::norm(full.heatmap, merged.heatmap, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(full.tip_histogram, merged.tip_histogram, cv::NORM_INF), 0.0);
  EXPECT_EQ(full.stats.detections, merged.stats.detections);
  EXPECT_EQ(full.stats.frames_total, merged.stats.frames_total);
  EXPECT_EQ(full.sources, merged.sources);
}

TEST_F(BuildHeatmap, ImageFoldersAndHdf5SequencesToo) {
  // The same kind of frames as a folder of PNGs and as a lapfov.sequence/1 file (two sequences).
  const fs::path folder = dir_ / "frames";
  fs::create_directories(folder);
  data::SequenceWriter w(path("seqs.h5"));
  for (int sq = 0; sq < 2; ++sq) {
    data::SequenceMeta meta;
    meta.name = "s" + std::to_string(sq);
    meta.num_frames = 6;
    meta.width = 160;
    meta.height = 120;
    meta.K << 150, 0, 80, 0, 150, 60, 0, 0, 1;
    w.begin_sequence(meta);
    for (int i = 0; i < 6; ++i) {
      data::Frame f;
      f.image = cv::Mat(120, 160, CV_8UC3, cv::Scalar(100, 110, 120));
      cv::circle(f.image, {40 + 10 * i, 30 + 5 * sq}, 4, cv::Scalar(235, 20, 20), cv::FILLED);
      f.timestamp_s = i / 25.0;
      w.append(f);
      if (sq == 0) {
        cv::Mat bgr;
        cv::cvtColor(f.image, bgr, cv::COLOR_RGB2BGR);
        cv::imwrite((folder / ("f" + std::to_string(i) + ".png")).string(), bgr);
      }
    }
    w.end_sequence();
  }
  w.close();
  ASSERT_EQ(tool("--seg-model " + model_ + " --inputs " + folder.string() + " " + path("seqs.h5") +
                 " --out " + path("mixed.h5")),
            0);
  const data::HeatmapFile f = data::read_heatmap_file(path("mixed.h5"));
  EXPECT_EQ(f.stats.frames_total, 18);
  EXPECT_EQ(f.stats.detections, 18);
  EXPECT_EQ(f.sources.size(), 2u);
  EXPECT_EQ(f.heatmap.size(), cv::Size(160, 120));
}

// Frames far narrower than the figure's legend (a 40x30 folder): the heatmap at their size and a
// figure enlarged so the legend fits (it once failed in drawing, after every frame was read, and
// the heatmap was not written).
TEST_F(BuildHeatmap, TinyFramesGiveTheHeatmapAndAnEnlargedFigure) {
  const fs::path folder = dir_ / "tiny";
  fs::create_directories(folder);
  for (int i = 0; i < 4; ++i) {
    cv::Mat bgr(30, 40, CV_8UC3, cv::Scalar(120, 110, 100));
    cv::circle(bgr, {10 + 5 * i, 12}, 3, cv::Scalar(20, 20, 235), cv::FILLED);
    ASSERT_TRUE(cv::imwrite((folder / ("f" + std::to_string(i) + ".png")).string(), bgr));
  }
  std::string err;
  ASSERT_EQ(
      tool("--seg-model " + model_ + " --inputs " + folder.string() + " --out " + path("tiny.h5"),
           &err),
      0)
      << err;
  const data::HeatmapFile f = data::read_heatmap_file(path("tiny.h5"));
  EXPECT_EQ(f.stats.detections, 4);
  EXPECT_EQ(f.heatmap.size(), cv::Size(40, 30));
  const cv::Mat png = cv::imread(path("tiny.png"));
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 40 * ((planning::kMinFigureWidth + 39) / 40));
}

// --field-stop N fits each input's circular field stop on its first N frames and reports it; the
// distal tips of every instrument are then measured from the circle, and --min-edge-distance drops
// an end on the edge of the view (a red speck against the circle's rim here).
TEST_F(BuildHeatmap, FieldStopIsFittedPerInputAndEndsOnTheViewEdgeAreDropped) {
  const fs::path folder = dir_ / "scope";
  fs::create_directories(folder);
  const cv::Size size(320, 240);
  const cv::Point centre(160, 120);
  const int radius = 130;  // cut by the top and bottom of the frame
  for (int i = 0; i < 6; ++i) {
    cv::Mat bgr(size, CV_8UC3);
    cv::randu(bgr, cv::Scalar(60, 70, 130), cv::Scalar(110, 120, 190));
    cv::line(bgr, {0, 150}, {120 + 4 * i, 130}, cv::Scalar(20, 20, 235), 9);  // the instrument
    cv::circle(bgr, {centre.x + radius - 6, centre.y}, 5, cv::Scalar(20, 20, 235), cv::FILLED);
    cv::Mat outside(size, CV_8UC1, cv::Scalar(255));
    cv::circle(outside, centre, radius, cv::Scalar(0), cv::FILLED);
    bgr.setTo(cv::Scalar(4, 4, 4), outside);
    ASSERT_TRUE(cv::imwrite((folder / ("f" + std::to_string(i) + ".png")).string(), bgr));
  }
  const std::string base = "--seg-model " + model_ + " --inputs " + folder.string() +
                           " --tip-mode distal --instruments all --min-area-frac 0.0002 ";
  std::string err;
  ASSERT_EQ(tool(base + "--field-stop 4 --min-edge-distance 0.03 --out " + path("scope.h5"), &err),
            0)
      << err;
  const auto js = nlohmann::json::parse(std::ifstream(path("scope.json")));
  const auto& stop = js["inputs"][0]["field_stop"];
  ASSERT_TRUE(stop.is_object()) << js.dump(1);
  EXPECT_NEAR(stop["radius_px"].get<double>(), radius, 3.0);
  EXPECT_NEAR(stop["centre_px"][0].get<double>(), centre.x, 3.0);
  EXPECT_NEAR(stop["centre_px"][1].get<double>(), centre.y, 3.0);
  // One tip a frame, the instrument's: its end, well inside the view.
  const data::HeatmapFile f = data::read_heatmap_file(path("scope.h5"));
  ASSERT_EQ(f.tip_points.rows, 6);
  for (int r = 0; r < f.tip_points.rows; ++r)
    EXPECT_LT(f.tip_points.at<double>(r, 0) * size.width, 160.0) << "row " << r;
  // Without the margin the speck at the rim gives a second "tip" in every frame; without
  // --field-stop nothing is fitted.
  ASSERT_EQ(tool(base + "--field-stop 4 --out " + path("scope_all.h5")), 0);
  EXPECT_EQ(data::read_heatmap_file(path("scope_all.h5")).tip_points.rows, 12);
  ASSERT_EQ(tool(base + "--out " + path("scope_border.h5")), 0);
  const auto js0 = nlohmann::json::parse(std::ifstream(path("scope_border.json")));
  EXPECT_FALSE(js0["inputs"][0].contains("field_stop"));
}

TEST_F(BuildHeatmap, EveryNSubsamples) {
  ASSERT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") +
                 " --every 4 --max-jump 0 --out " + path("every4.h5")),
            0);
  EXPECT_EQ(data::read_heatmap_file(path("every4.h5")).stats.frames_total, 50);
}

TEST_F(BuildHeatmap, BadInputFailsWithOneClearLine) {
  std::string err;
  EXPECT_EQ(
      tool("--seg-model " + model_ + " --inputs " + path("missing.mp4") + " --out " + path("x.h5"),
           &err),
      2);
  EXPECT_NE(err.find("missing.mp4: no such file"), std::string::npos) << err;
  {
    std::ofstream junk(path("junk.mp4"));
    junk << "this is not a video";
  }
  EXPECT_NE(
      tool("--seg-model " + model_ + " --inputs " + path("junk.mp4") + " --out " + path("x.h5"),
           &err),
      0);
  EXPECT_NE(err.find("junk.mp4: cannot read a frame (not a video?)"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;  // no decoder chatter
  EXPECT_EQ(
      tool("--seg-model " + model_ + " --inputs " + path("no_tool.avi") + " --out " + path("x.h5"),
           &err),
      2);
  EXPECT_NE(err.find("zero detections"), std::string::npos) << err;
  EXPECT_EQ(tool("--seg-model " + model_ + " --out " + path("x.h5"), &err), 2);
  EXPECT_NE(err.find("empty input list"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") + " --every 0 --out " +
                     path("x.h5"),
                 &err),
            2);
  EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") +
                     " --instruments all --tip-mode whole --out " + path("x.h5"),
                 &err),
            2);
  EXPECT_NE(err.find("--instruments all needs --tip-mode largest or distal"), std::string::npos)
      << err;
  // Not a heatmap file handed to --merge (NaN / wrong size at load: test_heatmap_io).
  EXPECT_EQ(tool("--merge " + path("junk.mp4") + " --out " + path("x.h5"), &err), 2);
  EXPECT_NE(err.find("junk.mp4: not an HDF5 file"), std::string::npos) << err;
}

TEST_F(BuildHeatmap, MissingOutputFolderFailsBeforeAnyFrameIsRead) {
  const std::string nowhere = path("no_such_folder");
  std::string err;
  EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") + " --out " + nowhere +
                     "/heatmap.h5",
                 &err),
            2);
  EXPECT_NE(err.find("--out " + nowhere + "/heatmap.h5: no such folder " + nowhere),
            std::string::npos)
      << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  // Checked before the inputs are opened: a bad input is not even reached.
  EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("missing.mp4") + " --out " +
                     nowhere + "/heatmap.h5",
                 &err),
            2);
  EXPECT_NE(err.find("no such folder " + nowhere), std::string::npos) << err;
  EXPECT_EQ(tool("--seg-model " + model_ + " --inputs " + path("half_a.avi") + " --png " + nowhere +
                     "/h.png --out " + path("x.h5"),
                 &err),
            2);
  EXPECT_NE(err.find("--png " + nowhere + "/h.png: no such folder"), std::string::npos) << err;
  EXPECT_EQ(tool("--merge " + path("x.h5") + " --out " + nowhere + "/merged.h5", &err), 2);
  EXPECT_NE(err.find("no such folder " + nowhere), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(nowhere));
}

// Options that cannot work are refused before any input is opened (the input here does not even
// exist): a bad --size once failed after every frame had been segmented. No fixture: nothing is
// read, so the shipped segmenter's path will do.
TEST(BuildHeatmapOptions, BadOptionsFailBeforeAnyInputIsOpened) {
  const fs::path dir = lapfov::testing::process_temp_dir() / "lapfov_test_build_heatmap_options";
  fs::create_directories(dir);
  auto tool = [&](const std::string& args, std::string& err) {
    const auto r = lapfov::testing::run_command(lapfov::testing::bin("build_heatmap " + args),
                                                dir / "stderr.txt");
    err = r.output;
    return r.code;
  };
  const std::string missing = (dir / "missing.mp4").string(), out = (dir / "x.h5").string();
  const std::string run = "--seg-model " LAPFOV_SOURCE_DIR "/weights/seg_phantom.pt --inputs " +
                          missing + " --out " + out + " ";
  const std::pair<std::string, std::string> cases[] = {
      {"--size 64", "--size must be WIDTHxHEIGHT"},
      {"--partial --truth-points " + (dir / "t.csv").string(), "not with --partial"},
      {"--field-stop 10", "--field-stop is for --tip-mode distal"},
      {"--tip-mode distal --field-stop 201", "--field-stop must be in [0, 200] frames"},
      {"--tip-mode distal --min-edge-distance 0.02",
       "--min-edge-distance is for --tip-mode distal --instruments all"}};
  std::string err;
  for (const auto& [args, message] : cases) {
    EXPECT_EQ(tool(run + args, err), 2) << args;
    EXPECT_NE(err.find(message), std::string::npos) << args << ": " << err;
    EXPECT_EQ(err.find("missing.mp4"), std::string::npos) << args << ": " << err;
  }
  EXPECT_EQ(tool("--merge " + (dir / "missing.h5").string() + " --size 64 --out " + out, err), 2);
  EXPECT_NE(err.find("--size must be WIDTHxHEIGHT"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}
