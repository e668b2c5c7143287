// train_seg / eval_seg on bad input: one clear line and a non-zero exit; and a run killed with
// SIGKILL mid-training resumes from its checkpoint when the command is repeated.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/run_tool.hpp"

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
  lapfov::testing::ToolRun train(const std::string& more = "", const std::string& epochs = "1") {
    return run_cmd(kBin + "/train_seg --data " + (dir_ / "set").string() + " --out " +
                       (dir_ / "out").string() + " --holdout-last 1 --epochs " + epochs +
                       " --width-mult 0.125 --input-height 64 "
                       "--input-width 96 --threads 1 " +
                       more,
                   dir_);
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
