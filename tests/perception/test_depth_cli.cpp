// End-to-end checks of train_robodepth / eval_depth / warp_check / robodepth_ensemble on tiny
// rendered sequences:
// outputs, resume, empty bins, and one clear error line (exit 2) for unusable input.
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/module_compare.hpp"
#include "common/ranks.hpp"
#include "common/run_tool.hpp"

#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/distributed.hpp"
#include "test_depth_scene.hpp"

namespace lapfov::perception {
namespace {

namespace fs = std::filesystem;

// Per process: ctest runs the DepthCli tests in parallel processes, each clearing its folder.
const fs::path kDir = lapfov::testing::process_temp_dir() / "lapfov_test_depth_cli";
constexpr int kW = 64, kH = 64;

// A textured plane at 0.1 m seen while the camera slides 2 mm per frame; `pose_scale` 1000 logs
// the poses in millimetres, 0 keeps the camera still; `tool_masks` false leaves out /tool_mask.
std::string write_sequence(const std::string& name, int frames, double pose_scale = 1.0,
                           bool tool_masks = true) {
  const std::string path = (kDir / name).string();
  data::SequenceWriter w(path);
  data::SequenceMeta m;
  m.name = "s0";
  m.num_frames = frames;
  m.height = kH;
  m.width = kW;
  m.K = testing::test_K(kW, kH, 60.0);
  m.T_ee_cam = core::make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.02));
  m.has_depth = m.has_tip_mask = true;
  m.has_tool_mask = tool_masks;
  w.begin_sequence(m);
  for (int i = 0; i < frames; ++i) {
    Eigen::Matrix4d T_base_cam = testing::camera_motion({0.002 * i, 0.001 * i, 0}, {0, 0, 1}, 0.0);
    T_base_cam.topRightCorner<3, 1>() += Eigen::Vector3d(0.3, 0.0, 0.0);
    const auto v = testing::render_plane(T_base_cam, m.K, kW, kH, 0.1);
    data::Frame f;
    auto hwc =
        (v.image.permute({1, 2, 0}) * 255.0).round().clamp(0, 255).to(torch::kUInt8).contiguous();
    f.image = cv::Mat(kH, kW, CV_8UC3, hwc.data_ptr()).clone();
    f.depth = cv::Mat(kH, kW, CV_32FC1, v.depth.contiguous().data_ptr<float>()).clone();
    f.tip_mask = cv::Mat::zeros(kH, kW, CV_8UC1);
    f.tip_mask(cv::Rect(28, 28, 8, 8)).setTo(1);
    if (tool_masks) {
      f.tool_mask = cv::Mat::zeros(kH, kW, CV_8UC1);
      f.tool_mask(cv::Rect(28, 28, 8, 36)).setTo(1);
    }
    Eigen::Matrix4d T_base_ee = T_base_cam * core::inverse(m.T_ee_cam);
    if (pose_scale == 0.0)
      T_base_ee = core::inverse(m.T_ee_cam);
    else
      T_base_ee.topRightCorner<3, 1>() *= pose_scale;
    f.T_base_ee = T_base_ee;
    f.timestamp_s = 0.1 * i;
    w.append(f);
  }
  w.end_sequence();
  w.close();
  return path;
}

lapfov::testing::ToolRun run(const std::string& args) {
  using namespace lapfov::testing;
  return run_command(bin(args), kDir / "cmd.log", Capture::kStdoutAndStderr);
}

// `args` fails (a non-zero exit) with a message that contains `needle`.
void expect_failure(const std::string& args, const std::string& needle) {
  const auto r = run(args);
  EXPECT_NE(r.code, 0) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
}

// A model the repository ships in weights/.
std::string shipped_model(const std::string& file) {
  return std::string(LAPFOV_SOURCE_DIR) + "/weights/" + file;
}

class DepthCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(kDir);
    fs::create_directories(kDir);
  }
};

constexpr const char* kTiny =
    " --width-mult 0.125 --input-height 64 --input-width 64 --batch-size 2 --max-pairs-per-epoch 4 "
    "--threads 1";

// The train_robodepth command line for `seq` into `out` with `args` (" --epochs 1 ...") and the
// tiny network; train() runs it.
std::string train_command(const std::string& seq, const std::string& out, const std::string& args) {
  return "train_robodepth --data " + seq + " --out " + out + args + kTiny;
}
lapfov::testing::ToolRun train(const std::string& seq, const std::string& out,
                               const std::string& args) {
  return run(train_command(seq, out, args));
}

// A JSON file a tool wrote (a model card, a report).
nlohmann::json read_json(const std::string& path) {
  return nlohmann::json::parse(std::ifstream(path));
}

TEST_F(DepthCli, TrainResumeEvalAndWarpCheck) {
  const std::string seq = write_sequence("ok.h5", 9);
  const std::string out = (kDir / "train").string();
  auto r = train(seq, out, " --val " + seq + " --epochs 1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("steps/s"), std::string::npos) << r.output;  // progress with rate
  for (const char* f : {"robodepth.pt", "robodepth.json", "curves.csv", "val_curves.csv",
                        "curves.png", "best.pt", "checkpoint/state.json"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  r = train(seq, out, " --epochs 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resuming"), std::string::npos) << r.output;
  const auto card = read_json(out + "/robodepth.json");
  EXPECT_EQ(card["training"]["epochs_run"].get<int>(), 2);

  const std::string ev = (kDir / "eval").string();
  r = run("eval_depth --depth-model " + out + "/robodepth.pt --data " + seq + " --out " + ev);
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream js(ev + "/depth_eval.json");
  std::stringstream text;
  text << js.rdbuf();
  EXPECT_EQ(text.str().find("NaN"), std::string::npos);
  const auto j = nlohmann::json::parse(text.str());
  ASSERT_EQ(j["methods"].size(), 2u);
  // Every tip is at 0.1 m: bins 1 and 3 are empty, reported as such.
  const auto& bins = j["methods"][0]["tip_depth"]["bins"];
  EXPECT_TRUE(bins[0]["empty"].get<bool>());
  EXPECT_TRUE(bins[0]["abs_rel_mean"].is_null());
  EXPECT_EQ(bins[1]["count"].get<int>(), 9);
  EXPECT_TRUE(fs::exists(ev + "/table2.md"));

  const std::string wc = (kDir / "warp").string();
  r = run("warp_check --data " + seq + " -m 0 -n 4 --out " + wc);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto w = read_json(wc + "/warp_check.json");
  EXPECT_LT(w["mean_error_valid"].get<double>(), 0.25 * w["mean_error_without_warp"].get<double>());
}

TEST_F(DepthCli, LevelSamplingAndAugmentationTrainAndAreRecordedInTheCard) {
  const std::string seq = write_sequence("aug.h5", 9);
  const std::string out = (kDir / "train_aug").string();
  auto r = train(seq, out, " --epochs 1 --pair-sampling level --aug-hflip 1 --color-jitter 0.2");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto card = read_json(out + "/robodepth.json");
  const auto& t = card["training"]["config"];
  EXPECT_EQ(t["pair_sampling"].get<std::string>(), "level") << card.dump(1);
  EXPECT_DOUBLE_EQ(t["hflip_p"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(t["color_jitter"].get<double>(), 0.2);
  expect_failure(train_command(seq, out, " --pair-sampling random"), "pair-sampling");
  expect_failure(train_command(seq, out, " --color-jitter 1.5"), "color-jitter");
}

// A run stopped after an epoch and started again trains the later epochs exactly as the
// uninterrupted run does (pair order, mirroring and colour jitter included); a changed setting is
// refused by name, and --no-resume starts over.
TEST_F(DepthCli, ResumeIsEpochExactAndChecksTheConfiguration) {
  const std::string seq = write_sequence("resume.h5", 9);
  const std::string clean = (kDir / "clean").string(), split = (kDir / "split").string();
  const std::string aug = " --aug-hflip 0.5 --color-jitter 0.2";
  auto r = train(seq, clean, " --epochs 3" + aug);
  ASSERT_EQ(r.code, 0) << r.output;
  r = train(seq, split, " --epochs 1" + aug);
  ASSERT_EQ(r.code, 0) << r.output;
  r = train(seq, split, " --epochs 3" + aug);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resuming"), std::string::npos) << r.output;
  // curves.csv rows without the elapsed time: epoch, step, loss, its terms, lr.
  auto curves = [](const std::string& dir) {
    std::ifstream in(dir + "/curves.csv");
    std::vector<std::string> rows;
    for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',')));
    return rows;
  };
  const auto a = curves(clean), b = curves(split);
  ASSERT_EQ(a.size(), 4u);  // header + one row per epoch
  EXPECT_EQ(a, b);

  r = train(seq, split, " --epochs 3 --lr 0.001" + aug);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("'learning_rate'"), std::string::npos) << r.output;
  r = train(seq, split, " --epochs 1 --lr 0.001 --no-resume" + aug);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("resuming"), std::string::npos) << r.output;
}

// --tool-weight trains, is recorded in the card, and needs the training files' tool masks.
TEST_F(DepthCli, ToolWeightTrainsIsRecordedAndNeedsToolMasks) {
  const std::string seq = write_sequence("tool.h5", 9);
  const std::string out = (kDir / "train_tool").string();
  auto r = train(seq, out, " --epochs 1 --tool-weight 4 --tool-dilate-px 1");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto card = read_json(out + "/robodepth.json");
  const auto& loss = card["training"]["config"]["loss"];
  EXPECT_DOUBLE_EQ(loss["tool_weight"].get<double>(), 4.0) << card.dump(1);
  EXPECT_EQ(loss["tool_dilate_px"].get<int>(), 1);
  const std::string bare = write_sequence("no_tool.h5", 9, 1.0, /*tool_masks=*/false);
  r = train(bare, (kDir / "train_bare").string(), " --epochs 1 --tool-weight 4");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("/sequences/s0: no tool_mask"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(kDir / "train_bare" / "robodepth.pt"));
  // Without the weight the masks are not needed.
  r = train(bare, (kDir / "train_bare").string(), " --epochs 1");
  EXPECT_EQ(r.code, 0) << r.output;
}

TEST_F(DepthCli, UnusableSequencesFailWithOneClearLine) {
  const std::string out = (kDir / "bad").string();
  struct Case {
    std::string file, expect;
  };
  const std::vector<Case> cases{{write_sequence("one.h5", 1), "at least 2"},
                                {write_sequence("still.h5", 5, 0.0), "no baseline"},
                                {write_sequence("mm.h5", 5, 1000.0), "millimetres"}};
  for (const auto& c : cases) {
    const auto r = train(c.file, out, " --epochs 1");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("train_robodepth: error:"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("/sequences/s0"), std::string::npos) << r.output;
  }
  const auto r = run("eval_depth --data " + cases[0].file + " --out " + out);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--depth-model"), std::string::npos);
}

// The exported model is the best-validated epoch's: re-measured by eval_depth on the validation
// file it scores the lowest tip AbsRel of val_curves.csv, whichever epoch that was; --export last
// exports the last epoch instead.
TEST_F(DepthCli, ExportsTheBestValidatedEpoch) {
  const std::string seq = write_sequence("best.h5", 9);
  const std::string out = (kDir / "best").string();
  auto r = train(seq, out, " --val " + seq + " --epochs 4 --lr 3e-3");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream vc(out + "/val_curves.csv");
  std::string line;
  std::getline(vc, line);
  double best = 1e9;
  int best_epoch = 0, rows = 0;
  while (std::getline(vc, line)) {
    int epoch = 0;
    long step = 0;
    double tip = 0, dense = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%ld,%lf,%lf", &epoch, &step, &tip, &dense), 4) << line;
    ++rows;
    if (tip < best) best = tip, best_epoch = epoch;
  }
  ASSERT_EQ(rows, 4);
  const auto card = read_json(out + "/robodepth.json");
  EXPECT_EQ(card["training"]["exported_epoch"].get<int>(), best_epoch);
  EXPECT_NEAR(card["metrics"]["val_tip_abs_rel"].get<double>(), best, 1e-9);
  const std::string ev = (kDir / "best_eval").string();
  r = run("eval_depth --method net --depth-model " + out + "/robodepth.pt --data " + seq +
          " --out " + ev);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = read_json(ev + "/depth_eval.json");
  EXPECT_NEAR(j["methods"][0]["tip_depth"]["overall"]["abs_rel_mean"].get<double>(), best, 1e-4);

  r = train(seq, out + "_last", " --val " + seq + " --epochs 4 --lr 3e-3 --export last");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto last = read_json(out + "_last/robodepth.json");
  EXPECT_EQ(last["training"]["exported_epoch"].get<int>(), 4);

  // With weight averaging the averaged weights are what is validated and exported: the export,
  // re-measured, scores what the card says (the live weights would score something else).
  r = train(seq, out + "_ema", " --val " + seq + " --epochs 2 --lr 3e-3 --ema-decay 0.9");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto ema = read_json(out + "_ema/robodepth.json");
  EXPECT_DOUBLE_EQ(ema["training"]["config"]["ema_decay"].get<double>(), 0.9);
  r = run("eval_depth --method net --depth-model " + out + "_ema/robodepth.pt --data " + seq +
          " --out " + ev + "_ema");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto je = read_json(ev + "_ema/depth_eval.json");
  EXPECT_NEAR(je["methods"][0]["tip_depth"]["overall"]["abs_rel_mean"].get<double>(),
              ema["metrics"]["val_tip_abs_rel"].get<double>(), 1e-4);
}

// The masks can come from segmenters instead of the ground truth (the tip mask for both methods,
// the tool mask for the cylinder); the report names its mask sources, and a missing segmenter is
// one clear error.
TEST_F(DepthCli, EvaluatesWithSegmenterMasks) {
  const std::string seq = write_sequence("segmasks.h5", 5);
  const std::string seg = shipped_model("seg_phantom.pt");
  const std::string ev = (kDir / "segmasks_eval").string();
  auto r = run("eval_depth --method cylinder --data " + seq + " --out " + ev + " --tip-seg-model " +
               seg + " --tool-seg-model " + seg);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = read_json(ev + "/depth_eval.json");
  EXPECT_EQ(j["tip_mask_source"].get<std::string>(), seg);
  EXPECT_EQ(j["tool_mask_source"].get<std::string>(), seg);
  expect_failure("eval_depth --method cylinder --data " + seq + " --out " + ev +
                     " --tool-seg-model /nonexistent/seg.pt",
                 "/nonexistent/seg");
}

// The test-time motion scale is a third method on the same frames: causal (frames before the gap
// keep x1 and get no estimate), counted in the report; a negative gap is one clear error.
TEST_F(DepthCli, MotionScaleIsReportedAsAThirdMethodOnTheSameFrames) {
  const std::string seq = write_sequence("motion.h5", 9);
  const std::string model = shipped_model("robodepth_phantom.pt");
  const std::string ev = (kDir / "motion_eval").string();
  auto r = run("eval_depth --method net --depth-model " + model + " --data " + seq + " --out " +
               ev + " --motion-scale-gap 4 --motion-scale-roi 10 --motion-scale-min-baseline 0");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = read_json(ev + "/depth_eval.json");
  ASSERT_EQ(j["methods"].size(), 2u);
  EXPECT_NE(j["methods"][1]["method"].get<std::string>().find("motion scale"), std::string::npos);
  EXPECT_EQ(j["methods"][1]["frames"], j["methods"][0]["frames"]);
  EXPECT_EQ(j["motion_scale"]["estimates_tried"].get<int>(), 5);  // frames 4..8
  EXPECT_GT(j["motion_scale"]["estimates_accepted"].get<int>(), 0);
  EXPECT_EQ(j["methods"][1]["method"].get<std::string>().find("no scale estimate"),
            std::string::npos);
  {  // No estimate accepted (a baseline no pair of these frames has): the row says it is x1.
    const std::string ev0 = (kDir / "motion_eval_none").string();
    const auto r0 = run("eval_depth --method net --depth-model " + model + " --data " + seq +
                        " --out " + ev0 + " --motion-scale-gap 4 --motion-scale-min-baseline 0.5");
    ASSERT_EQ(r0.code, 0) << r0.output;
    const auto j0 = read_json(ev0 + "/depth_eval.json");
    EXPECT_EQ(j0["motion_scale"]["estimates_accepted"].get<int>(), 0);
    EXPECT_NE(j0["methods"][1]["method"].get<std::string>().find("no scale estimate accepted"),
              std::string::npos)
        << j0["methods"][1]["method"];
  }
  std::ifstream csv(ev + "/per_frame.csv");
  std::string line;
  std::getline(csv, line);
  int rows = 0;
  while (std::getline(csv, line)) {
    int frame = 0;
    char seqname[64];
    double gt = 0, net = 0, cyl = 0, ns = 0, cs = 0, scale = 0, scaled = 0;
    const auto c1 = line.find(',');
    ASSERT_EQ(std::sscanf(line.c_str() + c1 + 1, "%63[^,],%d,%lf,%lf,%lf,%lf,%lf,%lf,%lf", seqname,
                          &frame, &gt, &net, &cyl, &ns, &cs, &scale, &scaled),
              9)
        << line;
    ++rows;
    if (frame < 4) {
      EXPECT_DOUBLE_EQ(scale, 1.0) << line;
    }
    EXPECT_NEAR(scaled, net * scale, 1e-5 + 1e-4 * scaled) << line;
  }
  EXPECT_EQ(rows, 9);
  expect_failure("eval_depth --method net --depth-model " + model + " --data " + seq + " --out " +
                     ev + " --motion-scale-gap -1",
                 "motion-scale-gap");
}

// robodepth_ensemble end to end: a one-member ensemble scores what its member scores through
// eval_depth, the flip variant loads and records itself in the card, and a member with another
// input size or a missing file is one clear error that writes nothing.
TEST_F(DepthCli, EnsembleCombinesExportedModelsAndRefusesMismatchedMembers) {
  const std::string seq = write_sequence("ensemble.h5", 5);
  const std::string shipped = shipped_model("robodepth_phantom.pt");
  const std::string ens = (kDir / "ens1.pt").string();
  auto r = run("robodepth_ensemble --model " + shipped + " --out " + ens);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto tip_abs_rel = [&](const std::string& model, const std::string& name) {
    const std::string ev = (kDir / name).string();
    const auto e =
        run("eval_depth --method net --depth-model " + model + " --data " + seq + " --out " + ev);
    EXPECT_EQ(e.code, 0) << e.output;
    const auto j = read_json(ev + "/depth_eval.json");
    return j["methods"][0]["tip_depth"]["overall"]["abs_rel_mean"].get<double>();
  };
  EXPECT_NEAR(tip_abs_rel(ens, "ens1_eval"), tip_abs_rel(shipped, "shipped_eval"), 1e-5);

  const std::string flip = (kDir / "ens_flip.pt").string();
  r = run("robodepth_ensemble --model " + shipped + " " + shipped + " --flip --out " + flip);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto card = read_json((kDir / "ens_flip.json").string());
  EXPECT_EQ(card["kind"].get<std::string>(), "depth") << card.dump(1);
  ASSERT_TRUE(card.contains("ensemble")) << card.dump(1);
  EXPECT_TRUE(card["ensemble"]["flip"].get<bool>());
  EXPECT_EQ(card["ensemble"]["forwards_per_image"].get<int>(), 4);
  EXPECT_EQ(card["ensemble"]["members"].size(), 2u);
  const double flipped = tip_abs_rel(flip, "ens_flip_eval");
  EXPECT_TRUE(std::isfinite(flipped));

  const std::string seq_tiny = write_sequence("ensemble_tiny.h5", 9);
  const std::string tiny = (kDir / "ens_tiny").string();
  r = train(seq_tiny, tiny, " --epochs 1");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string bad = (kDir / "ens_bad.pt").string();
  r = run("robodepth_ensemble --model " + shipped + " " + tiny + "/robodepth.pt --out " + bad);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(tiny + "/robodepth.pt: input 64x64"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("share the input contract"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(bad));
  expect_failure("robodepth_ensemble --model " + shipped + " /nonexistent/member.pt --out " + bad,
                 "/nonexistent/member.pt");
  EXPECT_FALSE(fs::exists(bad));
}

// Data-parallel training (c10d Gloo, two local ranks). Without c10d in the build the tests say so.
#define SKIP_WITHOUT_C10D()                                                             \
  if (!distributed_available())                                                         \
  GTEST_SKIP() << "this build has no c10d Gloo (install libgloo-dev and reconfigure): " \
                  "data-parallel training is not tested"

// A tiny run of 10 pairs per epoch, `batch` pairs per step (per rank).
std::string ddp_command(const std::string& seq, const std::string& out, int batch,
                        const std::string& more) {
  return "train_robodepth --data " + seq + " --out " + out + " --batch-size " +
         std::to_string(batch) +
         " --max-pairs-per-epoch 10 --width-mult 0.125 --input-height 64 --input-width 64 "
         "--threads 1" +
         more;
}
// The equivalence run: one epoch of 5 global steps, BatchNorm frozen (each rank's batch
// statistics would differ from the global batch's), the last epoch exported.
constexpr const char* kEquivalence = " --epochs 1 --dist-timeout 60 --freeze-batch-norm";

// 2 ranks x 1 pair per step against 1 process x 2 pairs, same seed, 5 steps of the paper's loss
// (all 4 scales, reconstruction and smoothness): the same weights, to rounding.
TEST_F(DepthCli, TwoRanksTrainAsOneProcessWithTheGlobalBatch) {
  SKIP_WITHOUT_C10D();
  const std::string seq = write_sequence("ddp.h5", 9);
  const std::string one = (kDir / "ddp_one").string(), two = (kDir / "ddp_two").string();
  auto r = run(ddp_command(seq, one, 2, kEquivalence));
  ASSERT_EQ(r.code, 0) << r.output;
  auto ranks =
      lapfov::testing::start_ranks(2, lapfov::testing::bin(ddp_command(seq, two, 1, kEquivalence)),
                                   lapfov::testing::free_port(), kDir / "ddp_rank");
  ASSERT_EQ(lapfov::testing::wait_all(ranks), "");
  EXPECT_NE(ranks[0].output().find("2 ranks (gloo) x 1 pairs per step"), std::string::npos)
      << ranks[0].output();
  EXPECT_EQ(ranks[1].output().find("exported"), std::string::npos) << ranks[1].output();
  const auto card_one = read_json(one + "/robodepth.json"),
             card_two = read_json(two + "/robodepth.json");
  EXPECT_EQ(card_one["training"]["steps"].get<int>(), 5);
  EXPECT_EQ(card_two["training"]["steps"].get<int>(), 5);
  EXPECT_EQ(card_two["training"]["config"]["world_size"].get<int>(), 2);
  const auto d = lapfov::testing::weight_difference(one + "/robodepth.pt", two + "/robodepth.pt");
  std::cout << "train_robodepth 2 x 1 vs 1 x 2 pairs, 5 steps: relative difference " << d.global
            << " (worst tensor " << d.worst << ", " << d.worst_name << ", " << d.tensors
            << " tensors)\n";
  EXPECT_LE(d.global, 1e-5);
  EXPECT_LE(d.worst, 1e-5) << d.worst_name;
  // The comparison can fail: one process with 1 pair per step trains other weights.
  const std::string half = (kDir / "ddp_half").string();
  r = run(ddp_command(seq, half, 1, kEquivalence));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_GT(
      lapfov::testing::weight_difference(one + "/robodepth.pt", half + "/robodepth.pt").global,
      1e-4);
}

// A rank killed (SIGKILL) or stopped (SIGSTOP: hung) mid-training: the other exits non-zero
// within the timeout with one line naming the failed collective.
TEST_F(DepthCli, ADeadOrHungRankMakesTheOtherExitWithinTheTimeout) {
  SKIP_WITHOUT_C10D();
  const std::string seq = write_sequence("ddp_kill.h5", 9);
  for (const int sig : {SIGKILL, SIGSTOP}) {
    const std::string out = (kDir / ("ddp_kill" + std::to_string(sig))).string();
    auto ranks = lapfov::testing::start_ranks(
        2, lapfov::testing::bin(ddp_command(seq, out, 1, " --epochs 1000 --dist-timeout 5")),
        lapfov::testing::free_port(), kDir / ("ddp_kill" + std::to_string(sig) + "_rank"));
    ASSERT_TRUE(lapfov::testing::wait_for_output(ranks[0], "ranks (gloo)", 60.0))
        << ranks[0].output();
    std::this_thread::sleep_for(std::chrono::seconds(1));  // training
    ::kill(ranks[1].pid, sig);
    const auto t0 = std::chrono::steady_clock::now();
    const int code0 = ranks[0].wait();
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (sig == SIGSTOP) ::kill(ranks[1].pid, SIGKILL);
    ranks[1].wait();
    const std::string log = ranks[0].output();
    EXPECT_EQ(code0, 1) << log;
    EXPECT_NE(log.find("distributed training: rank 0 of 2: "), std::string::npos) << log;
    EXPECT_NE(log.find("timeout 5 s"), std::string::npos) << log;
    EXPECT_LT(waited, 5.0 + 15.0) << "signal " << sig << ": " << log;  // the timeout + slack
    std::cout << "signal " << sig << ": rank 0 exited " << code0 << " after " << waited << " s\n";
  }
}

// Runs `world` ranks of `command` to the end; false (with the logs) when one fails.
::testing::AssertionResult run_ranks(int world, const std::string& command,
                                     const std::string& logs) {
  auto ranks = lapfov::testing::start_ranks(world, lapfov::testing::bin(command),
                                            lapfov::testing::free_port(), kDir / logs);
  const std::string failed = lapfov::testing::wait_all(ranks);
  return failed.empty() ? ::testing::AssertionSuccess() : ::testing::AssertionFailure() << failed;
}

// A data-parallel run stopped after an epoch and started again by the same command trains on as
// the uninterrupted one (the same curves and weights); one process cannot resume it.
TEST_F(DepthCli, ADataParallelRunResumesAsTheUninterruptedOne) {
  SKIP_WITHOUT_C10D();
  const std::string seq = write_sequence("ddp_resume.h5", 9);
  const std::string clean = (kDir / "ddp_clean").string(), split = (kDir / "ddp_split").string();
  const std::string aug = " --aug-hflip 0.5 --color-jitter 0.2 --dist-timeout 60";
  ASSERT_TRUE(run_ranks(2, ddp_command(seq, clean, 1, " --epochs 2" + aug), "clean_rank"));
  ASSERT_TRUE(run_ranks(2, ddp_command(seq, split, 1, " --epochs 1" + aug), "split_rank"));
  ASSERT_TRUE(run_ranks(2, ddp_command(seq, split, 1, " --epochs 2" + aug), "resume_rank"));
  std::ifstream log(kDir / "resume_rank0.log");
  EXPECT_NE(std::string(std::istreambuf_iterator<char>(log), {}).find("resuming"),
            std::string::npos);
  auto curves = [](const std::string& dir) {
    std::ifstream in(dir + "/curves.csv");
    std::vector<std::string> rows;
    for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',')));
    return rows;
  };
  EXPECT_EQ(curves(clean), curves(split));
  EXPECT_LE(
      lapfov::testing::weight_difference(clean + "/robodepth.pt", split + "/robodepth.pt").global,
      1e-6);
  const auto r = run(ddp_command(seq, split, 1, " --epochs 3" + aug));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("world_size"), std::string::npos) << r.output;
}

// torchrun's variables, checked: one clear line and exit 2.
TEST_F(DepthCli, BadLaunchVariablesAreRefused) {
  const std::string seq = write_sequence("ddp_env.h5", 3);
  const std::string cmd =
      lapfov::testing::bin(ddp_command(seq, (kDir / "ddp_env").string(), 1, kEquivalence));
  for (const auto& [env, needle] : std::vector<std::pair<std::string, std::string>>{
           {"RANK=2 WORLD_SIZE=2", "RANK 2 is outside [0, WORLD_SIZE = 2)"},
           {"RANK=0", "RANK and WORLD_SIZE must be set together"},
           {"RANK=0 WORLD_SIZE=two", "WORLD_SIZE='two' is not an integer"},
           {"RANK=0 WORLD_SIZE=1 MASTER_PORT=70000", "MASTER_PORT must be in [1, 65535]"}}) {
    const auto r = lapfov::testing::run_command(env + " " + cmd, kDir / "env.log");
    EXPECT_EQ(r.code, 2) << env << "\n" << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << env << "\n" << r.output;
  }
}

}  // namespace
}  // namespace lapfov::perception
