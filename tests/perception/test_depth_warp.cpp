// Warping with known poses, SSIM and the RoboDepth loss (paper Eqs. (2), (4), (5)).
#include <gtest/gtest.h>

#include "lapfov/perception/depth_net.hpp"
#include "lapfov/perception/photometric.hpp"
#include "lapfov/perception/robodepth_loss.hpp"
#include "lapfov/perception/warp.hpp"
#include "test_depth_scene.hpp"

namespace lapfov::perception {
namespace {

using namespace testing;  // the shared scene (kW, kH, kF, kZ0) and its renderer

struct TwoViews {
  Eigen::Matrix3d K = test_K(kW, kH, kF);
  Eigen::Matrix4d T_base_cam_n = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d T_base_cam_m = camera_motion({0.004, -0.002, 0.003}, {0.3, 1.0, 0.2}, 0.02);
  testing::PlaneView n, m;
  torch::Tensor T_m_n;
  explicit TwoViews(double translation_scale = 1.0) {
    T_base_cam_m.topRightCorner<3, 1>() *= translation_scale;
    n = render_plane(T_base_cam_n, K, kW, kH, kZ0 * translation_scale, translation_scale);
    m = render_plane(T_base_cam_m, K, kW, kH, kZ0 * translation_scale, translation_scale);
    T_m_n = to_tensor(Eigen::Matrix4d(core::inverse(T_base_cam_m) * T_base_cam_n));
  }
};

double masked_mean(const torch::Tensor& err, const torch::Tensor& valid) {
  return ((err * valid).sum() / valid.sum().clamp_min(1.0)).item<double>();
}

TEST(DepthWarp, IdentityPoseReproducesImageExactly) {
  TwoViews v;
  auto w =
      warp_to_target(v.n.image.unsqueeze(0), v.n.depth.unsqueeze(0), to_tensor(v.K), torch::eye(4));
  EXPECT_LT((w.image[0] - v.n.image).abs().max().item<double>(), 1e-4);
  EXPECT_EQ(w.valid.sum().item<double>(), kW * kH);
}

TEST(DepthWarp, GroundTruthDepthReconstructsTarget) {
  TwoViews v;
  auto w = warp_to_target(v.m.image.unsqueeze(0), v.n.depth.unsqueeze(0), to_tensor(v.K), v.T_m_n);
  const auto err = photometric_error(v.n.image.unsqueeze(0), w.image);
  const double valid_share = w.valid.mean().item<double>();
  const double e_gt = masked_mean(err, w.valid);
  // Same warp with a 20 % depth error, and no warp at all, for scale.
  auto w_bad =
      warp_to_target(v.m.image.unsqueeze(0), 1.2 * v.n.depth.unsqueeze(0), to_tensor(v.K), v.T_m_n);
  const double e_bad =
      masked_mean(photometric_error(v.n.image.unsqueeze(0), w_bad.image), w_bad.valid);
  const double e_none =
      photometric_error(v.n.image.unsqueeze(0), v.m.image.unsqueeze(0)).mean().item<double>();
  EXPECT_GT(valid_share, 0.7);
  EXPECT_LT(e_gt, 0.005) << "bad " << e_bad << " none " << e_none;
  EXPECT_GT(e_bad, 5.0 * e_gt);
  EXPECT_GT(e_none, 10.0 * e_gt);
}

TEST(DepthWarp, OutOfViewPixelsAreMasked) {
  TwoViews v;
  // Move the source camera 3 cm sideways: at 10 cm depth and f = 80 px that shifts by 24 px, so
  // about a quarter of the target's columns fall outside the source.
  const Eigen::Matrix4d T = camera_motion({0.03, 0, 0}, {0, 0, 1}, 0.0);
  auto w = warp_to_target(v.n.image.unsqueeze(0), v.n.depth.unsqueeze(0), to_tensor(v.K),
                          to_tensor(core::inverse(T)));
  const double share = w.valid.mean().item<double>();
  EXPECT_NEAR(share, 1.0 - 24.0 / (kW - 1), 0.03);
  // Behind the camera is masked as well.
  auto w_behind = warp_to_target(v.n.image.unsqueeze(0), -v.n.depth.unsqueeze(0), to_tensor(v.K),
                                 torch::eye(4));
  EXPECT_EQ(w_behind.valid.sum().item<double>(), 0.0);
}

TEST(DepthWarp, ScaledIntrinsicsKeepPixelCentres) {
  const Eigen::Matrix3d K = test_K(320, 256, 250.0);
  const Eigen::Matrix3d Ks = scale_intrinsics(K, 320, 256, 160, 128);
  EXPECT_DOUBLE_EQ(Ks(0, 0), 125.0);
  EXPECT_DOUBLE_EQ(Ks(0, 2), (K(0, 2) + 0.5) * 0.5 - 0.5);
  EXPECT_DOUBLE_EQ(Ks(1, 2), (K(1, 2) + 0.5) * 0.5 - 0.5);
  // A full-resolution pixel centre maps to the same ray at half resolution.
  const Eigen::Vector3d ray = K.inverse() * Eigen::Vector3d(10.0, 20.0, 1.0);
  const Eigen::Vector3d ray_s =
      Ks.inverse() * Eigen::Vector3d((10.0 + 0.5) * 0.5 - 0.5, (20.0 + 0.5) * 0.5 - 0.5, 1.0);
  EXPECT_LT((ray - ray_s).norm(), 1e-12);
}

// Mirror augmentation: flipping both views, the depth, the intrinsics (off-centre principal
// point, with skew) and the pose gives exactly the flipped warp, and the loss of the mirrored pair
// at GT depth is as low as the original's.
TEST(DepthWarp, MirroredPairWarpsToTheMirroredImage) {
  TwoViews v;
  Eigen::Matrix3d K = v.K;
  K(0, 2) = 37.0;
  K(0, 1) = 0.8;
  const Eigen::Matrix4d T = core::inverse(v.T_base_cam_m) * v.T_base_cam_n;
  const auto src = v.m.image.unsqueeze(0), depth = v.n.depth.unsqueeze(0);
  const auto w = warp_to_target(src, depth, to_tensor(K), to_tensor(T));
  const auto wm = warp_to_target(src.flip({-1}), depth.flip({-1}),
                                 to_tensor(mirror_intrinsics(K, kW)), to_tensor(mirror_pose(T)));
  const auto both = w.valid.flip({-1}) * wm.valid;
  EXPECT_GT(both.mean().item<double>(), 0.6);
  EXPECT_EQ((w.valid.flip({-1}) != wm.valid).sum().item<int64_t>(), 0);
  EXPECT_LT(((wm.image - w.image.flip({-1})).abs() * both).max().item<double>(), 1e-4);
  // The mirrored pose is still rigid and mirroring twice is the identity.
  EXPECT_TRUE(core::is_rigid(mirror_pose(T), 1e-9));
  EXPECT_LT((mirror_pose(mirror_pose(T)) - T).norm(), 1e-12);
  EXPECT_LT((mirror_intrinsics(mirror_intrinsics(K, kW), kW) - K).norm(), 1e-12);
  RoboDepthLossOptions lo;
  lo.num_scales = 1;
  const double e = robodepth_loss({depth}, v.n.image.unsqueeze(0), src, to_tensor(v.K), v.T_m_n, lo)
                       .reconstruction.item<double>();
  const double em =
      robodepth_loss({depth.flip({-1})}, v.n.image.unsqueeze(0).flip({-1}), src.flip({-1}),
                     to_tensor(mirror_intrinsics(v.K, kW)), to_tensor(mirror_pose(T)), lo)
          .reconstruction.item<double>();
  EXPECT_NEAR(em, e, 1e-5);
}

TEST(DepthAugment, ColourJitterStaysInRangeKeepsGreyAndIsOffAtZero) {
  torch::manual_seed(5);
  TwoViews v;
  const auto img = torch::stack({v.n.image, v.m.image});
  EXPECT_TRUE(torch::equal(jitter_colours(img, 0.0), img));
  const auto j = jitter_colours(img, 0.3);
  EXPECT_EQ(j.sizes(), img.sizes());
  EXPECT_GE(j.min().item<double>(), 0.0);
  EXPECT_LE(j.max().item<double>(), 1.0);
  EXPECT_GT((j - img).abs().mean().item<double>(), 1e-3);
  // A grey image stays grey (saturation and contrast act per pixel on all channels alike).
  const auto grey = torch::rand({3, 1, 8, 8}).expand({3, 3, 8, 8}).contiguous();
  const auto jg = jitter_colours(grey, 0.3);
  EXPECT_LT((jg.select(1, 0) - jg.select(1, 2)).abs().max().item<double>(), 1e-6);
  EXPECT_THROW(jitter_colours(torch::rand({3, 8, 8}), 0.2), std::invalid_argument);
  EXPECT_THROW(jitter_colours(torch::rand({1, 1, 8, 8}), 0.2), std::invalid_argument);
  EXPECT_THROW(jitter_colours(img, 1.0), std::invalid_argument);
  EXPECT_THROW(jitter_colours(img, -0.1), std::invalid_argument);
  // Given draws: 0.5 is a factor of 1 (the image unchanged); each image's draws are its own, so a
  // batch jitters as its images one by one would (what data-parallel training relies on).
  EXPECT_TRUE(torch::allclose(jitter_colours(img, 0.3, torch::full({2, 3}, 0.5)), img));
  const auto u = torch::rand({2, 3});
  const auto both = jitter_colours(img, 0.3, u);
  EXPECT_TRUE(
      torch::allclose(both[1], jitter_colours(img.narrow(0, 1, 1), 0.3, u.narrow(0, 1, 1))[0]));
  EXPECT_THROW(jitter_colours(img, 0.3, torch::rand({3, 3})), std::invalid_argument);
}

TEST(DepthSsim, IdenticalImagesGiveOne) {
  torch::manual_seed(3);
  const auto x = torch::rand({2, 3, 17, 23});
  const auto s = ssim_map(x, x);
  EXPECT_LT((s - 1.0).abs().max().item<double>(), 1e-5);
  EXPECT_LT(photometric_error(x, x).abs().max().item<double>(), 1e-6);
}

TEST(DepthSsim, HandComputed3x3Window) {
  // On a 3x3 image the centre pixel's 3x3 window is the whole image (reflection padding is not
  // touched), so SSIM there is the textbook formula over the nine values.
  const std::vector<float> xv{0.1f, 0.5f, 0.9f, 0.3f, 0.7f, 0.2f, 0.6f, 0.4f, 0.8f};
  const std::vector<float> yv{0.2f, 0.4f, 0.8f, 0.3f, 0.9f, 0.1f, 0.5f, 0.5f, 0.6f};
  double mx = 0, my = 0;
  for (int i = 0; i < 9; ++i) mx += xv[i] / 9.0, my += yv[i] / 9.0;
  double sxx = 0, syy = 0, sxy = 0;
  for (int i = 0; i < 9; ++i) {
    sxx += xv[i] * xv[i] / 9.0;
    syy += yv[i] * yv[i] / 9.0;
    sxy += xv[i] * yv[i] / 9.0;
  }
  sxx -= mx * mx;
  syy -= my * my;
  sxy -= mx * my;
  const double C1 = 1e-4, C2 = 9e-4;
  const double expected =
      (2 * mx * my + C1) * (2 * sxy + C2) / ((mx * mx + my * my + C1) * (sxx + syy + C2));
  const auto x = torch::tensor(xv).view({1, 1, 3, 3});
  const auto y = torch::tensor(yv).view({1, 1, 3, 3});
  const double got = ssim_map(x, y)[0][0][1][1].item<double>();
  EXPECT_NEAR(got, expected, 1e-5);
  EXPECT_LT(expected, 0.95);  // the case is not trivially 1
  // Eq. (4) at that pixel.
  const double l1c = std::abs(xv[4] - yv[4]);
  const double eq4 = 0.85 / 2 * (1 - expected) + 0.15 * l1c;
  EXPECT_NEAR(photometric_error(x, y)[0][0][1][1].item<double>(), eq4, 1e-5);
}

TEST(DepthSmoothness, ZeroForConstantMapAndEdgeAware) {
  const auto img_flat = torch::full({1, 3, 8, 8}, 0.5);
  auto img_edge = img_flat.clone();
  img_edge.index_put_({torch::indexing::Slice(), torch::indexing::Slice(), torch::indexing::Slice(),
                       torch::indexing::Slice(4, torch::indexing::None)},
                      1.0);
  auto step = torch::full({1, 1, 8, 8}, 0.1);
  step.index_put_({torch::indexing::Slice(), torch::indexing::Slice(), torch::indexing::Slice(),
                   torch::indexing::Slice(4, torch::indexing::None)},
                  0.2);
  EXPECT_EQ(edge_aware_smoothness(torch::full({1, 1, 8, 8}, 0.1), img_flat).item<double>(), 0.0);
  // A depth step is cheaper where the image has an edge too.
  EXPECT_LT(edge_aware_smoothness(step, img_edge).item<double>(),
            edge_aware_smoothness(step, img_flat).item<double>());
}

// d loss / d depth-scale at depth = s * GT: positive for s > 1 (gradient descent lowers depth),
// negative for s < 1. All four scales and the paper's weights are used.
double loss_slope_at(double s, const std::string& brightness = "none", double source_gain = 1.0) {
  TwoViews v;
  auto scale = torch::tensor(s, torch::requires_grad());
  const auto gt = v.n.depth.unsqueeze(0);
  std::vector<torch::Tensor> depths;
  for (int k = 0; k < 4; ++k) {
    const auto d = (k == 0) ? gt : torch::avg_pool2d(gt, 1 << k, 1 << k);
    depths.push_back(d * scale);
  }
  RoboDepthLossOptions opt;
  opt.brightness = brightness;
  auto terms = robodepth_loss(depths, v.n.image.unsqueeze(0), v.m.image.unsqueeze(0) * source_gain,
                              to_tensor(v.K), v.T_m_n, opt);
  terms.total.backward();
  return scale.grad().item<double>();
}

TEST(DepthLoss, GradientPushesScaledDepthBack) {
  EXPECT_GT(loss_slope_at(1.1), 0.0);
  EXPECT_LT(loss_slope_at(0.9), 0.0);
}

// The exposure alignment (loss.brightness = gain): a source view 30 % darker (the scope's light
// farther away) is matched at GT depth as if it were not, and the depth gradient survives it.
TEST(DepthLoss, BrightnessGainAlignsADarkerSourceAndKeepsTheGradient) {
  TwoViews v;
  const auto gt = v.n.depth.unsqueeze(0);
  auto recon = [&](const std::string& mode, double source_gain) {
    RoboDepthLossOptions opt;
    opt.brightness = mode;
    opt.num_scales = 1;
    return robodepth_loss({gt}, v.n.image.unsqueeze(0), v.m.image.unsqueeze(0) * source_gain,
                          to_tensor(v.K), v.T_m_n, opt)
        .reconstruction.item<double>();
  };
  const double same = recon("none", 1.0);
  EXPECT_GT(recon("none", 0.7), same + 0.02);
  EXPECT_NEAR(recon("gain", 0.7), same, 0.005);
  EXPECT_GT(loss_slope_at(1.1, "gain", 0.7), 0.0);
  EXPECT_LT(loss_slope_at(0.9, "gain", 0.7), 0.0);
  RoboDepthLossOptions bad;
  bad.brightness = "histogram";
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(DepthLoss, PerPixelGradientPointsTowardsTruth) {
  TwoViews v;
  for (double s : {1.1, 0.9}) {
    auto depth = (v.n.depth.unsqueeze(0) * s).detach().requires_grad_(true);
    RoboDepthLossOptions opt;
    opt.num_scales = 1;
    auto terms = robodepth_loss({depth}, v.n.image.unsqueeze(0), v.m.image.unsqueeze(0),
                                to_tensor(v.K), v.T_m_n, opt);
    terms.total.backward();
    const auto g = depth.grad();
    const auto nz = g.abs() > 0;
    // Share of pixels whose gradient step moves depth towards GT.
    const double agree =
        ((s > 1 ? g > 0 : g < 0) & nz).sum().item<double>() / nz.sum().item<double>();
    EXPECT_GT(agree, 0.75) << "s=" << s;
  }
}

// loss.tool_weight: the mask grows by dilate_px (a square), its pixels weigh 1 + w.
TEST(DepthLoss, ToolWeightMapDilatesTheMask) {
  auto mask = torch::zeros({1, 1, 8, 8});
  mask[0][0][3][4] = 1.0;
  const auto w0 = tool_weight_map(mask, 4.0, 0);
  EXPECT_DOUBLE_EQ(w0.sum().item<double>(), 64 + 4.0);
  EXPECT_DOUBLE_EQ(w0[0][0][3][4].item<double>(), 5.0);
  const auto w1 = tool_weight_map(mask, 4.0, 1);
  EXPECT_DOUBLE_EQ(w1.sum().item<double>(), 64 + 9 * 4.0);
  EXPECT_DOUBLE_EQ(w1[0][0][2][5].item<double>(), 5.0);
  EXPECT_DOUBLE_EQ(w1[0][0][1][4].item<double>(), 1.0);
  EXPECT_THROW(tool_weight_map(torch::zeros({1, 8, 8}), 4.0, 1), std::invalid_argument);
  RoboDepthLossOptions bad;
  bad.tool_weight = -1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad.tool_weight = std::nan("");
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

// With pixel weights L_re is the weighted mean of Eq. (4) over the valid pixels; weights of one
// change nothing, and a wrongly shaped weight is refused.
TEST(DepthLoss, PixelWeightsGiveTheWeightedMeanOfEq4) {
  TwoViews v;
  RoboDepthLossOptions lo;
  lo.num_scales = 1;
  const auto depth = v.n.depth.unsqueeze(0) * 1.1;  // a wrong depth: a nonzero error map
  const auto tgt = v.n.image.unsqueeze(0), src = v.m.image.unsqueeze(0);
  const auto plain = robodepth_loss({depth}, tgt, src, to_tensor(v.K), v.T_m_n, lo);
  const auto ones = robodepth_loss({depth}, tgt, src, to_tensor(v.K), v.T_m_n, lo, {}, {},
                                   torch::ones({1, 1, kH, kW}));
  EXPECT_NEAR(ones.reconstruction.item<double>(), plain.reconstruction.item<double>(), 1e-7);
  torch::manual_seed(3);
  const auto w = 1.0 + 9.0 * torch::rand({1, 1, kH, kW});
  const auto weighted = robodepth_loss({depth}, tgt, src, to_tensor(v.K), v.T_m_n, lo, {}, {}, w);
  const double expect =
      ((plain.error_map * plain.valid * w).sum() / (plain.valid * w).sum()).item<double>();
  EXPECT_NEAR(weighted.reconstruction.item<double>(), expect, 1e-6);
  EXPECT_GT(std::abs(expect - plain.reconstruction.item<double>()), 1e-5);  // the weights matter
  EXPECT_THROW(robodepth_loss({depth}, tgt, src, to_tensor(v.K), v.T_m_n, lo, {}, {},
                              torch::ones({1, 1, kH, kW / 2})),
               std::invalid_argument);
}

// The scale experiment in miniature: the same images with every translation doubled must give
// twice the depth. A coarse per-pixel log-depth field is fitted by Adam from the same start.
double fitted_depth(double translation_scale) {
  TwoViews v(translation_scale);
  auto log_d = torch::full({1, 1, kH / 8, kW / 8}, std::log(0.14), torch::requires_grad());
  torch::optim::Adam opt({log_d}, torch::optim::AdamOptions(0.03));
  RoboDepthLossOptions lo;
  for (int it = 0; it < 150; ++it) {
    auto d0 = torch::exp(
        torch::nn::functional::interpolate(log_d, torch::nn::functional::InterpolateFuncOptions()
                                                      .size(std::vector<int64_t>{kH, kW})
                                                      .mode(torch::kBilinear)
                                                      .align_corners(false)));
    std::vector<torch::Tensor> ds{d0};
    for (int k = 1; k < 4; ++k) ds.push_back(torch::avg_pool2d(d0, 1 << k, 1 << k));
    auto terms = robodepth_loss(ds, v.n.image.unsqueeze(0), v.m.image.unsqueeze(0), to_tensor(v.K),
                                v.T_m_n, lo);
    opt.zero_grad();
    terms.total.backward();
    opt.step();
  }
  return torch::exp(log_d).median().item<double>();
}

TEST(DepthLoss, MetricScaleFollowsThePoses) {
  const double d1 = fitted_depth(1.0), d2 = fitted_depth(2.0);
  EXPECT_NEAR(d1, kZ0, 0.05 * kZ0);
  EXPECT_NEAR(d2 / d1, 2.0, 0.2);  // within 10 %
}

TEST(DepthNet, DispToDepthEndpointsAndInverse) {
  const auto d = disp_to_depth(torch::tensor({0.0, 1.0, 0.3}), 0.01, 1.0);
  EXPECT_NEAR(d[0].item<double>(), 1.0, 1e-6);
  EXPECT_NEAR(d[1].item<double>(), 0.01, 1e-6);
  EXPECT_NEAR(depth_to_disp(d[2].item<double>(), 0.01, 1.0), 0.3, 1e-5);
}

}  // namespace
}  // namespace lapfov::perception
