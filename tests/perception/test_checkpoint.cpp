// The trainers' checkpoint: round trip of weights, buffers, optimizer state, LibTorch's generator
// and the trainer state; a different configuration refused by name; an interrupted save (an
// exception mid-write, or leftovers of a killed one) leaving the previous checkpoint loadable.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "common/run_tool.hpp"
#include "lapfov/perception/checkpoint.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;
using nlohmann::json;

namespace {

fs::path temp_dir() {
  return lapfov::testing::per_test_dir("lapfov_ckpt_");
}

// Parameters and a BatchNorm buffer, so both kinds of tensor are covered.
struct NetImpl : torch::nn::Module {
  NetImpl() {
    fc1 = register_module("fc1", torch::nn::Linear(4, 6));
    bn = register_module("bn", torch::nn::BatchNorm1d(6));
    fc2 = register_module("fc2", torch::nn::Linear(6, 2));
  }
  torch::Tensor forward(const torch::Tensor& x) { return fc2(torch::relu(bn(fc1(x)))); }
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  torch::nn::BatchNorm1d bn{nullptr};
};
TORCH_MODULE(Net);

// Fails while being written, after the files before it are on disk.
struct ExplodingImpl : torch::nn::Module {
  void save(torch::serialize::OutputArchive&) const override {
    throw std::runtime_error("disk full");
  }
};
TORCH_MODULE(Exploding);

torch::optim::Adam adam(Net& net) {
  return torch::optim::Adam(net->parameters(), torch::optim::AdamOptions(1e-2));
}

void train_steps(Net& net, torch::optim::Adam& opt, int steps) {
  for (int i = 0; i < steps; ++i) {
    const torch::Tensor x = torch::randn({8, 4}), y = torch::randn({8, 2});
    opt.zero_grad();
    torch::mse_loss(net->forward(x), y).backward();
    opt.step();
  }
}

void expect_same_tensors(const Net& a, const Net& b) {
  const auto pa = a->named_parameters(), pb = b->named_parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (const auto& kv : pa) EXPECT_TRUE(torch::equal(kv.value(), pb[kv.key()])) << kv.key();
  const auto ba = a->named_buffers(), bb = b->named_buffers();
  ASSERT_EQ(ba.size(), bb.size());
  for (const auto& kv : ba) EXPECT_TRUE(torch::equal(kv.value(), bb[kv.key()])) << kv.key();
}

void expect_same_adam_state(Net& a, torch::optim::Adam& oa, Net& b, torch::optim::Adam& ob) {
  const auto pa = a->parameters(), pb = b->parameters();
  for (size_t i = 0; i < pa.size(); ++i) {
    const auto& sa = static_cast<const torch::optim::AdamParamState&>(
        *oa.state().at(c10::guts::to_string(pa[i].unsafeGetTensorImpl())));
    const auto& sb = static_cast<const torch::optim::AdamParamState&>(
        *ob.state().at(c10::guts::to_string(pb[i].unsafeGetTensorImpl())));
    EXPECT_EQ(sa.step(), sb.step()) << i;
    EXPECT_TRUE(torch::equal(sa.exp_avg(), sb.exp_avg())) << i;
    EXPECT_TRUE(torch::equal(sa.exp_avg_sq(), sb.exp_avg_sq())) << i;
  }
}

const json kConfig = {{"lr", 0.01},
                      {"betas", {0.9, 0.999}},
                      {"augment", {{"hflip_p", 0.5}, {"rotate_deg", 10}}},
                      {"data", "set1"}};

}  // namespace

TEST(Checkpoint, RoundTripRestoresWeightsOptimizerGeneratorAndState) {
  const fs::path dir = temp_dir();
  torch::manual_seed(1);
  Net net;
  auto opt = adam(net);
  train_steps(net, opt, 3);
  const lp::Checkpoint ckpt((dir / "checkpoint").string());
  EXPECT_FALSE(ckpt.exists());
  const json state = {{"epoch", 2}, {"next_batch", 7}, {"rng", "12345 678"}};
  ckpt.save(kConfig, state, {{"model", net.get()}}, opt);
  ASSERT_TRUE(ckpt.exists());
  const torch::Tensor next_draw = torch::rand({4});

  torch::manual_seed(99);  // other weights, other generator state
  Net back;
  auto back_opt = adam(back);
  const json loaded = ckpt.load(kConfig, {{"model", back.get()}}, back_opt);
  EXPECT_EQ(loaded, state);
  expect_same_tensors(net, back);
  expect_same_adam_state(net, opt, back, back_opt);
  EXPECT_TRUE(torch::equal(torch::rand({4}), next_draw));  // LibTorch's generator restored

  // And they train on identically.
  torch::manual_seed(5);
  train_steps(net, opt, 2);
  torch::manual_seed(5);
  train_steps(back, back_opt, 2);
  expect_same_tensors(net, back);

  ckpt.remove();
  EXPECT_FALSE(ckpt.exists());
  fs::remove_all(dir);
}

TEST(Checkpoint, DifferentConfigurationIsRefusedNamingTheField) {
  const fs::path dir = temp_dir();
  torch::manual_seed(1);
  Net net;
  auto opt = adam(net);
  const lp::Checkpoint ckpt((dir / "checkpoint").string());
  ckpt.save(kConfig, json::object(), {{"model", net.get()}}, opt);

  auto refused_field = [&](const json& config) {
    Net other;
    auto other_opt = adam(other);
    try {
      ckpt.load(config, {{"model", other.get()}}, other_opt);
    } catch (const lp::CheckpointMismatch& e) {
      EXPECT_NE(std::string(e.what()).find("'" + e.field() + "'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("--no-resume"), std::string::npos) << e.what();
      return e.field();
    }
    return std::string("(accepted)");
  };
  json c = kConfig;
  c["augment"]["hflip_p"] = 0.25;
  EXPECT_EQ(refused_field(c), "augment.hflip_p");
  c = kConfig;
  c["betas"][1] = 0.99;
  EXPECT_EQ(refused_field(c), "betas[1]");
  c = kConfig;
  c["seed"] = 3;  // a field the checkpoint does not have
  EXPECT_EQ(refused_field(c), "seed");
  c = kConfig;
  c.erase("data");
  EXPECT_EQ(refused_field(c), "data");
  c = kConfig;
  c["lr"] = 0.001;
  Net other;
  auto other_opt = adam(other);
  try {
    ckpt.load(c, {{"model", other.get()}}, other_opt);
    ADD_FAILURE() << "accepted a different lr";
  } catch (const lp::CheckpointMismatch& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'lr' is 0.01 there and 0.001 now"), std::string::npos) << what;
  }
  EXPECT_EQ(lp::first_difference(kConfig, kConfig), "");
  EXPECT_EQ(refused_field(kConfig), "(accepted)");
  fs::remove_all(dir);
}

TEST(Checkpoint, InterruptedSaveLeavesThePreviousCheckpointLoadable) {
  const fs::path dir = temp_dir(), cdir = dir / "checkpoint";
  torch::manual_seed(1);
  Net net;
  auto opt = adam(net);
  train_steps(net, opt, 2);
  const lp::Checkpoint ckpt(cdir.string());
  ckpt.save(kConfig, {{"epoch", 1}}, {{"model", net.get()}}, opt);
  Net first;  // a copy of the saved weights
  {
    auto o = adam(first);
    ckpt.load(kConfig, {{"model", first.get()}}, o);
  }

  // An exception halfway through a save (model.pt already written, the rest not).
  train_steps(net, opt, 2);
  Exploding bomb;
  EXPECT_THROW(ckpt.save(kConfig, {{"epoch", 2}}, {{"model", net.get()}, {"ema", bomb.get()}}, opt),
               std::runtime_error);
  // What a process killed during a save leaves: a half-written generation and state.json.tmp.
  fs::create_directories(cdir / "000099");
  std::ofstream(cdir / "000099" / "model.pt") << "truncated";
  std::ofstream(cdir / "state.json.tmp") << "{\"format\": 1, \"gener";

  Net back;
  auto back_opt = adam(back);
  EXPECT_EQ(ckpt.load(kConfig, {{"model", back.get()}}, back_opt), (json{{"epoch", 1}}));
  expect_same_tensors(first, back);

  // The next save commits and clears the leftovers.
  ckpt.save(kConfig, {{"epoch", 3}}, {{"model", net.get()}}, opt);
  int generations = 0;
  for (const auto& e : fs::directory_iterator(cdir)) generations += e.is_directory();
  EXPECT_EQ(generations, 1);
  EXPECT_FALSE(fs::exists(cdir / "state.json.tmp"));
  Net last;
  auto last_opt = adam(last);
  EXPECT_EQ(ckpt.load(kConfig, {{"model", last.get()}}, last_opt), (json{{"epoch", 3}}));
  expect_same_tensors(net, last);
  fs::remove_all(dir);
}

TEST(Checkpoint, AtomicFileWritesReplaceWholeFiles) {
  const fs::path dir = temp_dir();
  const std::string p = (dir / "curves.csv").string();
  lp::write_file_atomic(p, "a,b\n1,2\n");
  lp::write_file_atomic(p, "a,b\n3,4\n");
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "a,b\n3,4\n");
  EXPECT_FALSE(fs::exists(p + ".tmp"));

  torch::manual_seed(3);
  Net a, b;
  lp::save_module_atomic(*a, (dir / "best.pt").string());
  lp::load_module(*b, (dir / "best.pt").string());
  expect_same_tensors(a, b);
  fs::remove_all(dir);
}
