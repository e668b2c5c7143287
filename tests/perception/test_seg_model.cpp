// UNet11 shapes, TorchScript export -> reload equality (C++ and, when present, PyTorch), hash
// verification, overfitting four images, and resume-after-interruption reproducing a clean run.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "common/scratch.hpp"
#include "common/seg_model_card.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/perception/checkpoint.hpp"
#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/perception/seg_metrics.hpp"
#include "lapfov/perception/seg_train.hpp"
#include "lapfov/perception/unet11.hpp"

namespace fs = std::filesystem;
namespace ld = lapfov::data;
namespace lp = lapfov::perception;

namespace {

// Traces `net` (in eval mode) at a 1 x 3 x h x w example and saves it to `path`.
void export_unet11(lp::UNet11& net, const std::string& path, int h, int w) {
  lp::trace_to_torchscript(*net, "UNet11", torch::rand({1, 3, h, w}), [&](const torch::Tensor& x) {
    return net->forward(x);
  }).save(path);
}

fs::path temp_dir(const std::string& name) {
  fs::path p = lapfov::testing::process_temp_dir() / ("lapfov_segm_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A toy "instrument": dark shaft ending in a bright metallic tip disc on a textured background.
ld::SegmentationSample toy_sample(int k, int h = 64, int w = 96) {
  cv::RNG rng(100 + k);
  ld::SegmentationSample s;
  s.id = "toy" + std::to_string(k);
  cv::Mat noise(h / 8, w / 8, CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, 90, 200);
  cv::resize(noise, s.image, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
  const cv::Point tip(rng.uniform(20, w - 20), rng.uniform(16, h - 16));
  cv::line(s.image, tip, {w - 1, h - 1}, cv::Scalar(30, 30, 35), 7);
  s.mask = cv::Mat::zeros(h, w, CV_8UC1);
  cv::ellipse(s.mask, tip, {9, 6}, 30.0 * k, 0, 360, cv::Scalar(1), cv::FILLED);
  s.image.setTo(cv::Scalar(215, 220, 230), s.mask);
  return s;
}

lp::SegTrainOptions tiny_options() {
  lp::SegTrainOptions o;
  o.width_mult = 0.25;
  o.batch_norm = true;
  o.input_height = 64;
  o.input_width = 96;
  o.batch_size = 2;
  o.seed = 11;
  o.threads = 1;
  o.augment.enabled = false;
  o.checkpoint_every_batches = 1;
  return o;
}

bool python_torch_available() {
  return std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
}

}  // namespace

TEST(UNet11, OutputShapeAndWidth) {
  torch::manual_seed(0);
  lp::UNet11 full{lp::UNet11Options{}};
  lp::UNet11 eighth{lp::UNet11Options{}.width_mult(0.125)};
  int64_t n_full = 0, n_eighth = 0;
  for (const auto& p : full->parameters()) n_full += p.numel();
  for (const auto& p : eighth->parameters()) n_eighth += p.numel();
  // TernausNet-11 (VGG11 encoder 9.2M + decoder) has about 22.9M parameters at full width.
  EXPECT_GT(n_full, 20'000'000);
  EXPECT_LT(n_full, 26'000'000);
  EXPECT_LT(n_eighth, n_full / 50);  // parameters scale ~ width^2
  torch::NoGradGuard g;
  EXPECT_EQ(eighth->forward(torch::rand({2, 3, 64, 96})).sizes(),
            (std::vector<int64_t>{2, 2, 64, 96}));
  EXPECT_THROW(lp::UNet11(lp::UNet11Options{}.width_mult(0.01)), std::invalid_argument);
}

TEST(Export, TorchScriptReloadMatchesEagerAtAnotherSize) {
  torch::manual_seed(1);
  lp::UNet11 net{lp::UNet11Options{}.width_mult(0.125).batch_norm(true)};
  // Non-trivial BN statistics so the buffers matter.
  net->train();
  {
    torch::NoGradGuard g;
    for (int i = 0; i < 3; ++i) net->forward(torch::rand({2, 3, 64, 64}) * 0.5 + 0.3);
  }
  net->eval();
  const fs::path dir = temp_dir("export");
  const std::string path = (dir / "seg.pt").string();
  export_unet11(net, path, 64, 96);
  lp::testing::write_segmentation_card(path, "unet11", 64, 96);

  // Plain torch::jit::load (no card, no classes of ours involved in the module).
  torch::jit::Module back = torch::jit::load(path);
  back.eval();
  torch::NoGradGuard g;
  // A different batch and size than the tracing example: nothing shape-dependent is baked in.
  const torch::Tensor x = torch::rand({2, 3, 96, 128});
  const torch::Tensor eager = net->forward(x);
  const torch::Tensor loaded = back.forward({x}).toTensor();
  ASSERT_EQ(loaded.sizes(), eager.sizes());
  EXPECT_LT((loaded - eager).abs().max().item<double>(), 1e-5);
  // The graph holds parameters as attributes, not constants.
  EXPECT_TRUE(back.hasattr("conv1__conv__weight"));
  EXPECT_TRUE(back.hasattr("dec2__up__weight"));

  // Verified loader; then a flipped byte must be refused.
  EXPECT_NO_THROW(lp::load_torchscript(path));
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    char c = 0;
    f.read(&c, 1);
    f.seekp(100);
    c ^= 0x5a;
    f.write(&c, 1);
  }
  EXPECT_THROW(lp::load_torchscript(path), lapfov::data::DataError);  // sha256 mismatch
  fs::remove_all(dir);
}

// A segmenter of more than two classes (e.g. background, shaft, tip): the tip probability is the
// softmax of class 1 over the logits resized to the image, and the tip mask is where class 1 is
// the argmax, which is not "probability above one half" once there are three classes.
TEST(SegmentationModel, MoreThanTwoClassesGiveTheSoftmaxAndTheArgmaxOfClassOne) {
  torch::manual_seed(4);
  lp::UNet11 net{lp::UNet11Options{}.width_mult(0.125).num_classes(3)};
  net->eval();
  const fs::path dir = temp_dir("three_classes");
  const std::string path = (dir / "seg3.pt").string();
  export_unet11(net, path, 64, 96);
  lp::testing::write_segmentation_card(path, "unet11", 64, 96);
  const auto seg = lp::SegmentationModel::load(path);
  cv::Mat rgb(75, 130, CV_8UC3);
  cv::randu(rgb, 0, 255);
  const cv::Mat prob = seg.predict_prob(rgb), mask = seg.predict_mask(rgb);
  // The reference: the eager network on the same tensor, its logits resized to the image.
  torch::NoGradGuard g;
  const torch::Tensor logits =
      lp::testing::resize_logits(net->forward(lp::rgb_to_tensor(rgb, 96, 64)), rgb.rows, rgb.cols);
  const torch::Tensor p1 = torch::softmax(logits, 1).select(1, 1)[0].contiguous();
  const torch::Tensor arg = (logits.argmax(1)[0] == 1).to(torch::kUInt8).contiguous();
  const cv::Mat want_prob(rgb.rows, rgb.cols, CV_32FC1, p1.data_ptr<float>());
  const cv::Mat want_mask(rgb.rows, rgb.cols, CV_8UC1, arg.data_ptr<std::uint8_t>());
  ASSERT_EQ(prob.size(), want_prob.size());
  EXPECT_LT(cv::norm(prob, want_prob, cv::NORM_INF), 1e-5);
  ASSERT_EQ(mask.size(), want_mask.size());
  ASSERT_EQ(mask.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(mask != want_mask), 0);
  // The case that tells the two rules apart occurs: class 1 the argmax at under one half.
  EXPECT_GT(cv::countNonZero(want_mask & (want_prob < 0.5f)), 0);
  fs::remove_all(dir);
}

TEST(Export, PyTorchLoadsTheFileWithIdenticalOutput) {
  if (!python_torch_available()) GTEST_SKIP() << "/usr/bin/python3 with torch not available";
  torch::manual_seed(2);
  lp::UNet11 net{lp::UNet11Options{}.width_mult(0.125)};
  net->eval();
  const fs::path dir = temp_dir("py");
  const std::string path = (dir / "seg.pt").string();
  export_unet11(net, path, 64, 64);
  const torch::Tensor x = torch::rand({1, 3, 64, 96}).contiguous();
  std::ofstream((dir / "x.bin").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(x.data_ptr<float>()), x.numel() * sizeof(float));
  std::ostringstream cmd;
  cmd << "/usr/bin/python3 -c \"import torch, numpy as np; m = torch.jit.load('" << path
      << "'); m.eval(); x = torch.from_numpy(np.fromfile('" << (dir / "x.bin").string()
      << "', dtype=np.float32).reshape(1,3,64,96)); "
         "m(x).detach().numpy().astype(np.float32).tofile('"
      << (dir / "y.bin").string() << "')\"";
  ASSERT_EQ(std::system(cmd.str().c_str()), 0) << cmd.str();
  torch::NoGradGuard g;
  const torch::Tensor eager = net->forward(x).contiguous();
  std::vector<float> y(eager.numel());
  std::ifstream in((dir / "y.bin").string(), std::ios::binary);
  in.read(reinterpret_cast<char*>(y.data()), y.size() * sizeof(float));
  ASSERT_TRUE(in.good());
  double max_diff = 0;
  for (size_t i = 0; i < y.size(); ++i)
    max_diff = std::max(max_diff, std::abs(double(y[i]) - eager.data_ptr<float>()[i]));
  EXPECT_LT(max_diff, 1e-5);
  fs::remove_all(dir);
}

TEST(Training, OverfitsFourImages) {
  std::vector<ld::SegmentationSample> four;
  for (int k = 0; k < 4; ++k) four.push_back(toy_sample(k));
  lp::SegTrainOptions o = tiny_options();
  o.epochs = 40;
  o.checkpoint_every_batches = 1000;
  const fs::path dir = temp_dir("overfit");
  std::ostringstream log;
  const lp::SegTrainResult r = lp::train_segmentation(o, four, four, dir.string(), log);
  ASSERT_TRUE(r.complete);
  EXPECT_GT(r.best_val_iou, 0.95) << log.str();
  // The exported best model, through the inference API at the original size.
  const auto seg = lp::SegmentationModel::load(r.model_path);
  EXPECT_EQ(seg.card().input_width, 96);
  double iou = 0;
  for (const auto& s : four) iou += lp::seg_image_metrics(seg.predict_mask(s.image), s.mask).iou;
  EXPECT_GT(iou / 4, 0.95);
  fs::remove_all(dir);
}

TEST(Training, ResumeAfterInterruptionReproducesCleanRun) {
  std::vector<ld::SegmentationSample> train, val;
  for (int k = 0; k < 5; ++k) train.push_back(toy_sample(k));
  val.push_back(toy_sample(7));
  lp::SegTrainOptions o = tiny_options();
  o.width_mult = 0.125;
  o.epochs = 2;
  o.augment.enabled = true;
  const fs::path clean = temp_dir("clean"), broken = temp_dir("broken");
  std::ostringstream log;
  lp::SegTrainOptions longer = o;
  longer.epochs = 3;
  const lp::SegTrainResult a = lp::train_segmentation(longer, train, val, clean.string(), log);
  // Interrupted mid-epoch 1 (after 2 of 3 batches), then mid-epoch 2, then run to the end.
  lp::SegTrainOptions stop = o;
  stop.stop_after_batches = 2;
  EXPECT_TRUE(lp::train_segmentation(stop, train, val, broken.string(), log).stopped_early);
  const lp::SegTrainResult b1 = lp::train_segmentation(stop, train, val, broken.string(), log);
  EXPECT_TRUE(b1.resumed);
  EXPECT_TRUE(b1.stopped_early);
  const lp::SegTrainResult b2 = lp::train_segmentation(o, train, val, broken.string(), log);
  EXPECT_TRUE(b2.resumed);
  ASSERT_TRUE(b2.complete);
  // A finished run is not retrained; with more epochs it trains on as one longer run would.
  const lp::SegTrainResult again = lp::train_segmentation(o, train, val, broken.string(), log);
  EXPECT_TRUE(again.complete);
  EXPECT_EQ(again.history.size(), 2u);
  const lp::SegTrainResult b = lp::train_segmentation(longer, train, val, broken.string(), log);
  EXPECT_TRUE(b.resumed);
  ASSERT_TRUE(b.complete);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (size_t e = 0; e < a.history.size(); ++e) {
    EXPECT_NEAR(a.history[e].train_loss, b.history[e].train_loss, 1e-5) << "epoch " << e;
    EXPECT_NEAR(a.history[e].val_loss, b.history[e].val_loss, 1e-5) << "epoch " << e;
  }
  // A different configuration is refused, by name.
  lp::SegTrainOptions other = longer;
  other.lr = 5e-4;
  try {
    lp::train_segmentation(other, train, val, broken.string(), log);
    ADD_FAILURE() << "a different lr was resumed";
  } catch (const lp::CheckpointMismatch& e) {
    EXPECT_EQ(e.field(), "lr") << e.what();
  }
  // resume = false starts over.
  lp::SegTrainOptions fresh = o;
  fresh.resume = false;
  fresh.epochs = 1;
  fresh.stop_after_batches = 1;
  EXPECT_FALSE(lp::train_segmentation(fresh, train, val, broken.string(), log).resumed);
  fs::remove_all(clean);
  fs::remove_all(broken);
}

TEST(Training, FineTuneStartsFromExportedWeights) {
  std::vector<ld::SegmentationSample> s = {toy_sample(1), toy_sample(2)};
  lp::SegTrainOptions o = tiny_options();
  o.width_mult = 0.125;
  o.epochs = 1;
  const fs::path a = temp_dir("ft_a"), b = temp_dir("ft_b"), c = temp_dir("ft_c");
  std::ostringstream log;
  const lp::SegTrainResult base = lp::train_segmentation(o, s, s, a.string(), log);
  lp::SegTrainOptions ft = o;
  ft.init_model = base.model_path;
  ft.width_mult = 1.0;  // taken from the init model's card instead
  ft.lr = 1e-12;        // effectively no update: the fine-tuned model must equal its start
  const lp::SegTrainResult r = lp::train_segmentation(ft, s, s, b.string(), log);
  EXPECT_NE(log.str().find("from its card"), std::string::npos);
  EXPECT_NEAR(r.history[0].val_iou, base.history[0].val_iou, 0.05);
  // The same run without init_model (same seed, the card's width): a fresh start.
  lp::SegTrainOptions fresh = ft;
  fresh.init_model.clear();
  fresh.width_mult = 0.125;
  const lp::SegTrainResult f = lp::train_segmentation(fresh, s, s, c.string(), log);

  // Each exported model's parameters, read into a UNet11 of the init model's architecture.
  using Params = std::vector<std::pair<std::string, torch::Tensor>>;
  auto params = [](const std::string& path) {
    lp::UNet11Options arch;
    arch.width_mult(0.125).batch_norm(true);
    lp::UNet11 net(arch);
    lp::load_parameters_from(lp::load_torchscript(path), *net);
    Params out;
    for (const auto& p : net->named_parameters(true)) out.emplace_back(p.key(), p.value().clone());
    return out;
  };
  // Largest parameter difference (BatchNorm running statistics are buffers, which move in
  // training mode whatever the lr, so they are left out).
  auto max_gap = [](const Params& x, const Params& y) {
    EXPECT_EQ(x.size(), y.size());
    double gap = 0.0;
    for (size_t i = 0; i < std::min(x.size(), y.size()); ++i) {
      EXPECT_EQ(x[i].first, y[i].first);
      gap = std::max(gap, (x[i].second - y[i].second).abs().max().item<double>());
    }
    return gap;
  };
  const auto p_init = params(base.model_path);
  ASSERT_FALSE(p_init.empty());
  const double loaded_gap = max_gap(params(r.model_path), p_init);
  const double fresh_gap = max_gap(params(f.model_path), p_init);
  RecordProperty("loaded_max_param_gap", ::testing::PrintToString(loaded_gap));
  RecordProperty("fresh_max_param_gap", ::testing::PrintToString(fresh_gap));
  // One Adam step at lr 1e-12 moves a parameter by at most ~1e-12: the fine-tune started from the
  // init model's weights. The fresh start (same seed) begins at the base run's own initial
  // weights, one lr 1e-3 Adam step (~1e-3 per parameter) from the init model.
  EXPECT_LT(loaded_gap, 1e-8);
  EXPECT_GT(fresh_gap, 1e-4);
  fs::remove_all(a);
  fs::remove_all(b);
  fs::remove_all(c);
}
