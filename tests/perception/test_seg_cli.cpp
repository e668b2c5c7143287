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

namespace fs = std::filesystem;

namespace {

const std::string kBin = LAPFOV_BIN_DIR;

struct CmdResult {
  int code;
  std::string err;
};

CmdResult run_cmd(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = args + " >/dev/null 2>" + err.string();
  const int st = std::system(cmd.c_str());
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st), ss.str()};
}

class SegCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lapfov_segcli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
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
  CmdResult train(const std::string& more = "", const std::string& epochs = "1") {
    return run_cmd(kBin + "/train_seg --data " + (dir_ / "set").string() + " --out " +
                       (dir_ / "out").string() + " --holdout-last 1 --epochs " + epochs +
                       " --width-mult 0.125 --input-height 64 "
                       "--input-width 96 --threads 1 " +
                       more,
                   dir_);
  }
  CmdResult eval() {
    return run_cmd(kBin + "/eval_seg --seg-model " + (dir_ / "none.pt").string() + " --data " +
                       (dir_ / "set").string() + " --out " + (dir_ / "eval").string(),
                   dir_);
  }
  fs::path dir_;
};

void expect_error(const CmdResult& r, const std::string& fragment) {
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("error:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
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
  const CmdResult killed =
      run_cmd("timeout -s KILL 10 " + kBin + "/train_seg --data " + (dir_ / "set").string() +
                  " --out " + (dir_ / "out").string() +
                  " --holdout-last 1 --epochs 2000 --width-mult 0.125 --input-height 64 "
                  "--input-width 96 --threads 1 " +
                  cmd,
              dir_);
  ASSERT_EQ(killed.code, 137) << killed.err;  // killed, not finished
  ASSERT_TRUE(fs::exists(dir_ / "out/checkpoint/state.json")) << killed.err;
  const CmdResult again = train(cmd + " --stop-after-batches 1", "2000");
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.err.find("resuming"), std::string::npos) << again.err;
  EXPECT_EQ(again.err.find("at epoch 1, batch 0"), std::string::npos) << again.err;
}
