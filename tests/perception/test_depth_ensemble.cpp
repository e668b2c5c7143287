// Depth ensembles: the exported file's depth is the geometric mean of its members' (and of their
// mirrored views with flip), it round-trips through save/load and DepthPredictor, its card names
// the members, and members that do not share the input contract are refused by name.
#include <unistd.h>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "common/run_tool.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/perception/depth_ensemble.hpp"
#include "lapfov/perception/depth_net.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/model_card.hpp"
#include "lapfov/perception/model_io.hpp"

namespace lapfov::perception {
namespace {

namespace fs = std::filesystem;

struct Member {
  DepthNet net;
  std::string path;
};

Member export_member(const fs::path& dir, const std::string& name, int seed, int h = 64, int w = 96,
                     const std::string& kind = "depth") {
  torch::manual_seed(seed);
  DepthNetOptions o;
  o.width_mult = 0.125;
  DepthNet net(o);
  for (int i = 0; i < 2; ++i) net->forward(torch::rand({2, 3, h, w}));  // non-default BN stats
  net->eval();
  const std::string path = (dir / (name + ".pt")).string();
  export_depth_torchscript(net, h, w, path);
  ModelCard card;
  card.kind = kind;
  card.architecture = "robodepth_resnet18_style";
  card.input_height = h;
  card.input_width = w;
  card.dmin_m = 0.01;
  card.dmax_m = 1.0;
  card.extra_json = R"({"training": {"seed": )" + std::to_string(seed) + "}}";
  write_model_card(path, card);
  return {net, path};
}

class DepthEnsemble : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = lapfov::testing::per_test_dir("lapfov_test_depth_ensemble_"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(DepthEnsemble, GeometricMeanOfMembersAndOfTheirMirroredViews) {
  auto a = export_member(dir_, "a", 1), b = export_member(dir_, "b", 2);
  const std::string plain = (dir_ / "ens.pt").string(), flip = (dir_ / "ens_flip.pt").string();
  export_depth_ensemble({a.path, b.path}, {}, plain);
  DepthEnsembleOptions fo;
  fo.flip = true;
  export_depth_ensemble({a.path, b.path}, fo, flip);

  torch::NoGradGuard ng;
  const auto x = torch::rand({2, 3, 64, 96});
  const auto xf = torch::flip(x, {3});
  const auto da = a.net->forward_depth(x), db = b.net->forward_depth(x);
  const auto daf = torch::flip(a.net->forward_depth(xf), {3}),
             dbf = torch::flip(b.net->forward_depth(xf), {3});
  const auto want_plain = torch::sqrt(da * db);
  const auto want_flip = torch::pow(da * db * daf * dbf, 0.25);
  ASSERT_FALSE(torch::allclose(da, db, 1e-3, 1e-4));   // the members really differ
  ASSERT_FALSE(torch::allclose(daf, da, 1e-3, 1e-4));  // and so does the mirrored view

  auto got_plain = load_torchscript(plain).forward({x}).toTensor();
  auto got_flip = load_torchscript(flip).forward({x}).toTensor();
  ASSERT_EQ(got_plain.sizes(), da.sizes());
  EXPECT_LT((got_plain - want_plain).abs().max().item<double>(), 1e-6);
  EXPECT_LT((got_flip - want_flip).abs().max().item<double>(), 1e-6);

  // One member without flip is that member exactly.
  const std::string single = (dir_ / "single.pt").string();
  export_depth_ensemble({a.path}, {}, single);
  EXPECT_LT((load_torchscript(single).forward({x}).toTensor() - da).abs().max().item<double>(),
            1e-6);

  // The card carries the contract and names the members; DepthPredictor accepts the file.
  const ModelCard card = read_verified_card(flip);
  EXPECT_EQ(card.kind, "depth");
  EXPECT_EQ(card.architecture, "robodepth_ensemble");
  EXPECT_EQ(card.input_height, 64);
  EXPECT_EQ(card.input_width, 96);
  const auto extra = nlohmann::json::parse(card.extra_json);
  ASSERT_EQ(extra.at("ensemble").at("members").size(), 2u);
  EXPECT_EQ(extra["ensemble"]["members"][1]["sha256"], read_model_card(b.path).sha256);
  EXPECT_EQ(extra["ensemble"]["members"][1]["training"]["seed"], 2);
  EXPECT_EQ(extra["ensemble"]["forwards_per_image"], 4);
  DepthPredictor pred(flip);
  cv::Mat rgb(128, 192, CV_8UC3);
  cv::randu(rgb, 0, 255);
  const cv::Mat d = pred.predict(rgb);
  EXPECT_EQ(d.size(), rgb.size());
}

TEST_F(DepthEnsemble, MembersThatDoNotShareTheContractAreRefusedByName) {
  auto a = export_member(dir_, "a", 1);
  auto other_size = export_member(dir_, "wide", 3, 64, 128);
  auto seg = export_member(dir_, "seg", 4, 64, 96, "segmentation");
  const std::string out = (dir_ / "ens.pt").string();
  EXPECT_THROW(export_depth_ensemble({}, {}, out), std::invalid_argument);
  try {
    export_depth_ensemble({a.path, other_size.path}, {}, out);
    FAIL() << "members of different input size accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("wide.pt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(export_depth_ensemble({a.path, seg.path}, {}, out), std::invalid_argument);
  try {  // a missing member file is bad input, named
    export_depth_ensemble({a.path, (dir_ / "missing.pt").string()}, {}, out);
    FAIL() << "a missing member accepted";
  } catch (const lapfov::data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.pt: no such model file"), std::string::npos)
        << e.what();
  }
  DepthEnsembleOptions bad_extra;
  bad_extra.extra_json = "[1, 2";  // not JSON at all
  EXPECT_THROW(export_depth_ensemble({a.path}, bad_extra, out), std::invalid_argument);
  bad_extra.extra_json = "[1, 2]";  // JSON, but not an object
  EXPECT_THROW(export_depth_ensemble({a.path}, bad_extra, out), std::invalid_argument);
  EXPECT_FALSE(fs::exists(out));  // nothing half-written
  EXPECT_THROW(depth_ensemble_forward_source(0, false), std::invalid_argument);
}

}  // namespace
}  // namespace lapfov::perception
