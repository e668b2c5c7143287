// DepthNet shapes, Eq. (1) range, TorchScript export -> reload equality, DepthPredictor.
#include <unistd.h>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/scratch.hpp"
#include "lapfov/perception/depth_net.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/model_card.hpp"
#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/robodepth_train.hpp"

namespace lapfov::perception {
namespace {

namespace fs = std::filesystem;

DepthNetOptions small_options() {
  DepthNetOptions o;
  o.width_mult = 0.125;
  return o;
}

TEST(DepthNet, FourSigmoidScalesAndInitialDepth) {
  torch::manual_seed(0);
  DepthNet net(small_options());
  net->eval();
  torch::NoGradGuard ng;
  const auto disps = net->forward(torch::rand({2, 3, 64, 96}));
  ASSERT_EQ(disps.size(), 4u);
  for (int s = 0; s < 4; ++s) {
    EXPECT_EQ(disps[s].sizes(), (std::vector<int64_t>{2, 1, 64 >> s, 96 >> s}));
    EXPECT_GT(disps[s].min().item<double>(), 0.0);
    EXPECT_LT(disps[s].max().item<double>(), 1.0);
  }
  // The head's bias starts the untrained net near init_depth_m (10 cm), not at 2*Dmin.
  const double median = net->forward_depth(torch::rand({1, 3, 64, 96})).median().item<double>();
  EXPECT_GT(median, 0.05);
  EXPECT_LT(median, 0.2);
}

TEST(DepthNet, WidthMultiplierScalesParameters) {
  auto count = [](double w) {
    DepthNetOptions o;
    o.width_mult = w;
    DepthNet net(o);
    int64_t n = 0;
    for (const auto& p : net->parameters()) n += p.numel();
    return n;
  };
  const auto n_full = count(1.0), n_quarter = count(0.25);
  EXPECT_GT(n_full, 10'000'000);  // ResNet-18-sized encoder
  EXPECT_LT(n_quarter * 10, n_full);
}

TEST(DepthNet, OptionsValidate) {
  DepthNetOptions o;
  o.min_depth_m = 0.2;
  o.max_depth_m = 0.1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = DepthNetOptions{};
  o.width_mult = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

// A small net with non-default BatchNorm statistics (a few training-mode passes), exported at
// 64x96 with its card into a per-process folder `tag`; returns the model path.
std::string export_small_net(DepthNet& net, const std::string& tag, fs::path* dir) {
  for (int i = 0; i < 3; ++i) net->forward(torch::rand({2, 3, 64, 96}));
  *dir = lapfov::testing::process_temp_dir() / ("lapfov_test_depth_" + tag);
  fs::create_directories(*dir);
  const std::string path = (*dir / "robodepth.pt").string();
  export_depth_torchscript(net, 64, 96, path);
  ModelCard card;
  card.kind = "depth";
  card.input_height = 64;
  card.input_width = 96;
  card.dmin_m = 0.01;
  card.dmax_m = 1.0;
  write_model_card(path, card);
  return path;
}

// A seeded small net, exported (export_small_net) and reloaded; the folder goes with the fixture.
class ExportedDepthNet : public ::testing::Test {
 protected:
  void export_seeded(std::uint64_t seed, const std::string& tag) {
    torch::manual_seed(seed);
    net = DepthNet(small_options());
    path = export_small_net(net, tag, &dir);
    jm = load_torchscript(path);
  }
  ~ExportedDepthNet() override { fs::remove_all(dir); }
  DepthNet net{nullptr};
  fs::path dir;
  std::string path;
  torch::jit::Module jm;
};

TEST_F(ExportedDepthNet, ReloadGivesIdenticalDepth) {
  export_seeded(1, "export");
  net->eval();
  torch::NoGradGuard ng;
  for (auto shape : {std::vector<int64_t>{1, 3, 64, 96}, std::vector<int64_t>{2, 3, 128, 160}}) {
    const auto x = torch::rand(shape);
    const auto ref = net->forward_depth(x);
    const auto got = jm.forward({x}).toTensor();
    ASSERT_EQ(got.sizes(), ref.sizes());
    EXPECT_LT((got - ref).abs().max().item<double>(), 1e-6)
        << "shape " << shape[2] << "x" << shape[3];
  }

  // DepthPredictor resizes to the card's size and back.
  DepthPredictor pred(path);
  cv::Mat rgb(128, 192, CV_8UC3);
  cv::randu(rgb, 0, 255);
  const cv::Mat d = pred.predict(rgb);
  EXPECT_EQ(d.type(), CV_32FC1);
  EXPECT_EQ(d.size(), rgb.size());
  double lo, hi;
  cv::minMaxLoc(d, &lo, &hi);
  EXPECT_GE(lo, 0.01 - 1e-6);
  EXPECT_LE(hi, 1.0 + 1e-6);
}

// DepthPredictor::predict is the network's own forward on the documented input, built here by
// hand: area resize to the card's size, R, G, B planes, divided by 255; the depth is resized
// (bilinear) back to the image. A BGR image, or the same tensor without /255, gives another depth.
TEST_F(ExportedDepthNet, PredictEqualsTheNetworkOnTheDocumentedInput) {
  export_seeded(2, "predict");
  DepthPredictor pred(path);
  torch::NoGradGuard ng;

  // The network's depth at rgb's size, from a tensor built pixel by pixel.
  auto by_hand = [&](const cv::Mat& rgb, float scale) {
    cv::Mat small = rgb;
    if (rgb.rows != 64 || rgb.cols != 96)
      cv::resize(rgb, small, cv::Size(96, 64), 0, 0, cv::INTER_AREA);
    auto x = torch::empty({1, 3, 64, 96}, torch::kFloat32);
    auto xa = x.accessor<float, 4>();
    for (int y = 0; y < 64; ++y)
      for (int c = 0; c < 96; ++c)
        for (int ch = 0; ch < 3; ++ch) xa[0][ch][y][c] = small.at<cv::Vec3b>(y, c)[ch] * scale;
    const auto out = jm.forward({x}).toTensor().contiguous();
    EXPECT_EQ(out.sizes(), (std::vector<int64_t>{1, 1, 64, 96}));
    cv::Mat depth(64, 96, CV_32FC1);
    std::memcpy(depth.data, out.data_ptr<float>(), sizeof(float) * 64 * 96);
    if (rgb.rows == 64 && rgb.cols == 96) return depth;
    cv::Mat up;
    cv::resize(depth, up, rgb.size(), 0, 0, cv::INTER_LINEAR);
    return up;
  };
  auto max_diff = [](const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); };

  cv::RNG rng(7);
  for (const cv::Size size : {cv::Size(96, 64), cv::Size(192, 128), cv::Size(150, 100)}) {
    // Smooth colour blobs with distinct channels (as in a scene), not per-pixel noise.
    cv::Mat coarse(8, 12, CV_8UC3), rgb;
    rng.fill(coarse, cv::RNG::UNIFORM, 0, 256);
    cv::resize(coarse, rgb, size, 0, 0, cv::INTER_CUBIC);
    const cv::Mat got = pred.predict(rgb);
    ASSERT_EQ(got.size(), rgb.size());
    const cv::Mat ref = by_hand(rgb, 1.0f / 255.0f);
    // The same float graph on the same input: only summation-order rounding (1e-6 of ~0.1 m).
    const double gap = max_diff(got, ref);
    RecordProperty("predict_gap_" + std::to_string(size.width), ::testing::PrintToString(gap));
    EXPECT_LT(gap, 1e-5) << size;
    // Swapped channels, or no /255, change the depth by far more than that tolerance.
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    const double bgr_gap = max_diff(pred.predict(bgr), ref);
    const double raw_gap = max_diff(by_hand(rgb, 1.0f), ref);
    RecordProperty("bgr_gap_" + std::to_string(size.width), ::testing::PrintToString(bgr_gap));
    RecordProperty("no_255_gap_" + std::to_string(size.width), ::testing::PrintToString(raw_gap));
    EXPECT_GT(bgr_gap, 1e-3) << size;
    EXPECT_GT(raw_gap, 1e-3) << size;
  }
}

// The exported file also loads in Debian's python3-torch with the same outputs (SPEC §3). Skipped
// where no python3 with torch is installed.
TEST(DepthNet, ExportedModelMatchesInPython) {
  if (std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "no python3-torch";
  torch::manual_seed(5);
  DepthNet net(small_options());
  net->eval();
  const fs::path dir = lapfov::testing::process_temp_dir() / "lapfov_test_depth_py";
  fs::create_directories(dir);
  const std::string path = (dir / "m.pt").string(), out = (dir / "out.txt").string();
  export_depth_torchscript(net, 64, 96, path);
  // The same deterministic input on both sides.
  const auto x = (torch::sin(torch::arange(3 * 64 * 96, torch::kFloat32) * 0.37) * 0.5 + 0.5)
                     .view({1, 3, 64, 96});
  torch::NoGradGuard ng;
  const auto ref = net->forward_depth(x);
  const std::string py =
      "/usr/bin/python3 -c \"import torch; m = torch.jit.load('" + path +
      "'); x = (torch.sin(torch.arange(3*64*96, "
      "dtype=torch.float32)*0.37)*0.5+0.5).view(1,3,64,96); "
      "y = m(x); print(float(y.sum()), float(y[0,0,10,20]), float(y[0,0,50,70]))\" > " +
      out;
  ASSERT_EQ(std::system(py.c_str()), 0);
  std::ifstream in(out);
  double sum = 0, a = 0, b = 0;
  in >> sum >> a >> b;
  EXPECT_NEAR(sum, ref.sum().item<double>(), 1e-6 * std::abs(sum) + 1e-6);
  EXPECT_NEAR(a, ref[0][0][10][20].item<double>(), 1e-6);
  EXPECT_NEAR(b, ref[0][0][50][70].item<double>(), 1e-6);
  fs::remove_all(dir);
}

// Weight averaging: the exact blend over parameters and BatchNorm statistics, a copy at decay 0,
// and a clear error for modules of different shape.
TEST(DepthNet, EmaUpdateBlendsParametersAndBatchNormStatistics) {
  DepthNetOptions o;
  o.width_mult = 0.125;
  torch::manual_seed(1);
  DepthNet avg(o), live(o);
  {
    torch::NoGradGuard ng;
    for (auto& b : live->buffers())
      if (b.is_floating_point()) b.add_(0.5);  // distinct running statistics
  }
  std::vector<torch::Tensor> p0, b0;
  for (const auto& p : avg->parameters()) p0.push_back(p.detach().clone());
  for (const auto& b : avg->buffers()) b0.push_back(b.clone());
  ema_update(*avg, *live, 0.9);
  const auto pa = avg->parameters(), pl = live->parameters();
  for (size_t i = 0; i < pa.size(); ++i)
    ASSERT_TRUE(torch::allclose(pa[i], 0.9 * p0[i] + 0.1 * pl[i], 1e-5, 1e-6)) << i;
  const auto ba = avg->buffers(), bl = live->buffers();
  for (size_t i = 0; i < ba.size(); ++i) {
    if (ba[i].is_floating_point()) {
      ASSERT_TRUE(torch::allclose(ba[i], 0.9 * b0[i] + 0.1 * bl[i], 1e-5, 1e-6)) << i;
    }
  }
  ema_update(*avg, *live, 0.0);
  for (size_t i = 0; i < pa.size(); ++i) ASSERT_TRUE(torch::equal(pa[i], pl[i])) << i;
  DepthNetOptions wider = o;
  wider.width_mult = 0.25;
  DepthNet other(wider);
  EXPECT_THROW(ema_update(*avg, *other, 0.5), std::invalid_argument);
  RoboDepthTrainOptions t;
  t.ema_decay = 1.0;  // would never move off the initial weights
  EXPECT_THROW(t.validate(), std::invalid_argument);
}

TEST(DepthNet, ExportRejectsSizesNotMultipleOf32) {
  DepthNet net(small_options());
  EXPECT_THROW(export_depth_torchscript(
                   net, 60, 96, (lapfov::testing::process_temp_dir() / "never.pt").string()),
               std::invalid_argument);
}

// 32 is a multiple of 32 but too small: the 1/32 features are 1 px, which the decoder's reflection
// padding cannot pad (LibTorch failed with a stack trace in the first forward). The smallest side
// that runs, 64, does.
TEST(DepthNet, SidesBelow64AreRefusedAndTheSmallestAllowedRuns) {
  RoboDepthTrainOptions t;
  t.width = 64;
  t.height = 32;
  try {
    t.validate();
    FAIL() << "32 px accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at least 64, got 64x32"), std::string::npos) << e.what();
  }
  t.height = 64;
  EXPECT_NO_THROW(t.validate());
  DepthNet net(small_options());
  net->eval();
  torch::NoGradGuard no_grad;
  EXPECT_EQ(net->forward_depth(torch::rand({1, 3, 64, 64})).sizes(),
            torch::IntArrayRef({1, 1, 64, 64}));
  EXPECT_THROW(export_depth_torchscript(
                   net, 32, 64, (lapfov::testing::process_temp_dir() / "never.pt").string()),
               std::invalid_argument);
}

}  // namespace
}  // namespace lapfov::perception
