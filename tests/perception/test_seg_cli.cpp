// train_seg / eval_seg on bad input: one clear line and a non-zero exit; and a run killed with
// SIGKILL mid-training resumes from its checkpoint when the command is repeated.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/module_compare.hpp"
#include "common/ranks.hpp"
#include "common/run_tool.hpp"
#include "lapfov/perception/distributed.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kBin = LAPFOV_BIN_DIR;

lapfov::testing::ToolRun run_cmd(const std::string& command, const fs::path& dir) {
  return lapfov::testing::run_command(command, dir / "stderr.txt");
}

class SegCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = lapfov::testing::per_test_dir("lapfov_segcli_");
    fs::create_directories(dir_ / "set" / "images");
    fs::create_directories(dir_ / "set" / "masks");
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& id, int w = 96, int h = 64, int mask_w = 96, int extra = 0) {
    cv::Mat img(h, w, CV_8UC3, cv::Scalar(80, 100, 140));
    cv::Mat m = cv::Mat::zeros(h, mask_w, CV_8UC1);
    const cv::Point c(30 + 5 * static_cast<int>(id.size() % 3), 30);
    cv::circle(img, c, 8, cv::Scalar(230, 230, 230), cv::FILLED);
    cv::circle(m, c, 8, cv::Scalar(255), cv::FILLED);
    if (extra) m.at<uchar>(0, 0) = static_cast<uchar>(extra);
    cv::imwrite((dir_ / "set/images" / (id + ".png")).string(), img);
    cv::imwrite((dir_ / "set/masks" / (id + ".png")).string(), m);
  }
  // The train_seg command line into `out` (a folder of dir_); train() runs it.
  std::string train_command(const std::string& more = "", const std::string& epochs = "1",
                            const std::string& out = "out") {
    return kBin + "/train_seg --data " + (dir_ / "set").string() + " --out " +
           (dir_ / out).string() + " --holdout-last 1 --epochs " + epochs +
           " --width-mult 0.125 --input-height 64 --input-width 96 --threads 1 " + more;
  }
  lapfov::testing::ToolRun train(const std::string& more = "", const std::string& epochs = "1") {
    return run_cmd(train_command(more, epochs), dir_);
  }
  lapfov::testing::ToolRun eval() {
    return run_cmd(kBin + "/eval_seg --seg-model " + (dir_ / "none.pt").string() + " --data " +
                       (dir_ / "set").string() + " --out " + (dir_ / "eval").string(),
                   dir_);
  }
  fs::path dir_;
};

void expect_error(const lapfov::testing::ToolRun& r, const std::string& fragment) {
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("error:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(fragment), std::string::npos) << r.output;
}

}  // namespace

TEST_F(SegCli, EmptyFolder) {
  expect_error(train(), "no .png image");
  expect_error(eval(), "no .png image");
}

TEST_F(SegCli, MissingMask) {
  write("a");
  write("b");
  fs::remove(dir_ / "set/masks/b.png");
  expect_error(train(), "missing mask");
  expect_error(eval(), "missing mask");
}

TEST_F(SegCli, SizeMismatch) {
  write("a");
  write("b", 96, 64, 90);
  expect_error(train(), "differs from image size");
  expect_error(eval(), "differs from image size");
}

TEST_F(SegCli, NonBinaryMask) {
  write("a");
  write("b", 96, 64, 96, 7);
  expect_error(train(), "not binary");
  expect_error(eval(), "not binary");
}

TEST_F(SegCli, CorruptPng) {
  write("a");
  write("b");
  std::ofstream((dir_ / "set/images/b.png").string(), std::ios::trunc) << "\x89PNG garbage";
  expect_error(train(), "cannot decode image");
  expect_error(eval(), "cannot decode image");
}

// --paste-sources and --holdout-gap: the pasted instruments change the training (the model
// differs from the same run without them) and are named in the card; bad folders and a gap that
// leaves nothing are refused with one line.
TEST_F(SegCli, PasteSourcesAndHoldoutGap) {
  for (const char* id : {"a", "b", "c", "d"}) write(id);
  // Paste sources: a folder of this same layout, its instrument a bar instead of a disc.
  const fs::path src = dir_ / "paste";
  fs::create_directories(src / "images");
  fs::create_directories(src / "masks");
  cv::Mat img(40, 60, CV_8UC3, cv::Scalar(90, 60, 50)), m = cv::Mat::zeros(40, 60, CV_8UC1);
  cv::rectangle(img, {0, 15}, {59, 22}, cv::Scalar(240, 240, 240), cv::FILLED);
  cv::rectangle(m, {0, 15}, {59, 22}, cv::Scalar(255), cv::FILLED);
  cv::imwrite((src / "images/p.png").string(), img);
  cv::imwrite((src / "masks/p.png").string(), m);
  const auto sha_of = [&](const std::string& out) {
    std::ifstream js((dir_ / out / "model.json").string());
    return nlohmann::json::parse(js);
  };
  ASSERT_EQ(run_cmd(train_command("", "1", "plain"), dir_).code, 0);
  const auto r = run_cmd(
      train_command("--aug-paste-p 1 --paste-sources " + src.string(), "1", "pasted"), dir_);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto plain = sha_of("plain"), pasted = sha_of("pasted");
  EXPECT_NE(plain["sha256"], pasted["sha256"]);
  EXPECT_NE(pasted["training"]["config"]["data"].get<std::string>().find(
                "pasted instruments from " + src.string() + " (1 images)"),
            std::string::npos)
      << pasted["training"]["config"]["data"];
  // A source folder with no instrument, and one that does not exist.
  cv::imwrite((src / "masks/p.png").string(), cv::Mat::zeros(40, 60, CV_8UC1));
  expect_error(train("--aug-paste-p 1 --paste-sources " + src.string()),
               "--paste-sources has no instrument to paste");
  expect_error(train("--paste-sources " + (dir_ / "nowhere").string()), "nowhere");
  // 4 images, 1 held out: a gap of 3 leaves no training image.
  expect_error(train("--holdout-gap 3"), "--holdout-gap 3 leaves no training image");
  expect_error(run_cmd(kBin + "/train_seg --data " + (dir_ / "set").string() + " --out " +
                           (dir_ / "x").string() + " --holdout-gap 1",
                       dir_),
               "--holdout-gap needs --holdout-last");
}

TEST_F(SegCli, MissingModelCard) {
  write("a");
  std::ofstream((dir_ / "none.pt").string()) << "x";
  expect_error(eval(), "model card missing");
}

TEST_F(SegCli, KilledRunResumesWithTheSameCommand) {
  for (const char* id : {"a", "bb", "ccc", "d", "ee"}) write(id);
  // Long enough that SIGKILL lands mid-training; checkpoints every batch.
  const std::string cmd = "--checkpoint-every 1";
  const lapfov::testing::ToolRun killed =
      run_cmd("timeout -s KILL 10 " + kBin + "/train_seg --data " + (dir_ / "set").string() +
                  " --out " + (dir_ / "out").string() +
                  " --holdout-last 1 --epochs 2000 --width-mult 0.125 --input-height 64 "
                  "--input-width 96 --threads 1 " +
                  cmd,
              dir_);
  ASSERT_EQ(killed.code, 137) << killed.output;  // killed, not finished
  ASSERT_TRUE(fs::exists(dir_ / "out/checkpoint/state.json")) << killed.output;
  const lapfov::testing::ToolRun again = train(cmd + " --stop-after-batches 1", "2000");
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("resuming"), std::string::npos) << again.output;
  EXPECT_EQ(again.output.find("at epoch 1, batch 0"), std::string::npos) << again.output;
}

// Data-parallel training (c10d Gloo, two local ranks). Without c10d in the build the tests say so.
#define SKIP_WITHOUT_C10D()                                                             \
  if (!lapfov::perception::distributed_available())                                     \
  GTEST_SKIP() << "this build has no c10d Gloo (install libgloo-dev and reconfigure): " \
                  "data-parallel training is not tested"

// 2 ranks x 1 image per step against 1 process x 2 images, same seed, 5 steps with augmentation
// on (drawn per image): the same weights, to rounding. The loss is the cross entropy alone: the
// Lovasz and generalized Dice terms over a batch are not means of per-image terms (SPEC §10), so
// with them each rank's batch gives another loss than the global batch.
TEST_F(SegCli, TwoRanksTrainAsOneProcessWithTheGlobalBatch) {
  SKIP_WITHOUT_C10D();
  for (const char* id : {"a", "bb", "ccc", "d", "ee", "fff", "g", "hh", "iii", "j", "val"})
    write(id);
  const std::string ce = " --w-ce 1 --w-lovasz 0 --w-gdl 0 --keep-last --dist-timeout 60";
  auto r = run_cmd(train_command("--batch-size 2" + ce, "1", "one"), dir_);
  ASSERT_EQ(r.code, 0) << r.output;
  auto ranks = lapfov::testing::start_ranks(2, train_command("--batch-size 1" + ce, "1", "two"),
                                            lapfov::testing::free_port(), dir_ / "rank");
  ASSERT_EQ(lapfov::testing::wait_all(ranks), "");
  EXPECT_NE(ranks[0].output().find("2 ranks (gloo) x 1 images per step"), std::string::npos)
      << ranks[0].output();
  EXPECT_EQ(ranks[1].output(), "");  // rank 1 prints and writes nothing
  const auto d = lapfov::testing::weight_difference((dir_ / "one/model.pt").string(),
                                                    (dir_ / "two/model.pt").string());
  std::cout << "train_seg 2 x 1 vs 1 x 2 images, 5 steps: relative difference " << d.global
            << " (worst tensor " << d.worst << ", " << d.worst_name << ", " << d.tensors
            << " tensors)\n";
  EXPECT_LE(d.global, 1e-5);
  EXPECT_LE(d.worst, 1e-5) << d.worst_name;
  // The comparison can fail: one process with 1 image per step trains other weights.
  r = run_cmd(train_command("--batch-size 1" + ce, "1", "half"), dir_);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_GT(lapfov::testing::weight_difference((dir_ / "one/model.pt").string(),
                                               (dir_ / "half/model.pt").string())
                .global,
            1e-4);
}

// A rank killed mid-training: the other exits non-zero within the timeout, with one line.
TEST_F(SegCli, AKilledRankMakesTheOtherExitWithinTheTimeout) {
  SKIP_WITHOUT_C10D();
  for (const char* id : {"a", "bb", "ccc", "d", "ee"}) write(id);
  auto ranks =
      lapfov::testing::start_ranks(2, train_command("--batch-size 1 --dist-timeout 5", "2000"),
                                   lapfov::testing::free_port(), dir_ / "rank");
  ASSERT_TRUE(lapfov::testing::wait_for_output(ranks[0], "ranks (gloo)", 60.0))
      << ranks[0].output();
  ::kill(ranks[1].pid, SIGKILL);
  const auto t0 = std::chrono::steady_clock::now();
  const int code0 = ranks[0].wait();
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ranks[1].wait();
  const std::string log = ranks[0].output();
  EXPECT_EQ(code0, 1) << log;
  EXPECT_NE(log.find("train_seg: error: distributed training: rank 0 of 2: "), std::string::npos)
      << log;
  EXPECT_LT(waited, 5.0 + 15.0) << log;  // the timeout + slack
}
