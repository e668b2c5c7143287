// Loss terms of paper Eq. 1 against values computed by hand on 4-pixel images.
#include <gtest/gtest.h>

#include "lapfov/perception/seg_loss.hpp"

namespace lp = lapfov::perception;

namespace {

// probs [1,2,1,4] from the class-1 probabilities; target [1,1,4].
torch::Tensor probs_from_p1(std::vector<double> p1, torch::Dtype dt = torch::kFloat) {
  torch::Tensor t1 = torch::tensor(p1, torch::kDouble).view({1, 1, 1, 4});
  return torch::cat({1.0 - t1, t1}, 1).to(dt);
}
torch::Tensor target(std::vector<int64_t> y) {
  return torch::tensor(y).view({1, 1, 4});
}

}  // namespace

TEST(SegLoss, CrossEntropyHandValue) {
  // Pixel 0: logits (0, ln 3) -> p1 = 3/4, target 1 -> -ln(3/4); pixel 1: (0,0), target 0 -> ln 2.
  torch::Tensor logits = torch::tensor({0.0, 0.0, std::log(3.0), 0.0}).view({1, 2, 1, 2});
  torch::Tensor y = torch::tensor({1, 0}, torch::kLong).view({1, 1, 2});
  const double expect = 0.5 * (-std::log(0.75) + std::log(2.0));
  EXPECT_NEAR(lp::seg_cross_entropy(logits, y).item<double>(), expect, 1e-6);
}

TEST(SegLoss, LovaszGradOfSortedGroundTruth) {
  // gt sorted by decreasing error [1,0,0,1]: Jaccard of the growing prefix sets is
  // [1/2, 2/3, 3/4, 1] -> differences [1/2, 1/6, 1/12, 1/4] (Berman et al. 2018, Alg. 1).
  torch::Tensor g = lp::lovasz_grad(torch::tensor({1.f, 0.f, 0.f, 1.f}));
  const double e[4] = {0.5, 1.0 / 6, 1.0 / 12, 0.25};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(g[i].item<double>(), e[i], 1e-6) << i;
  EXPECT_NEAR(g.sum().item<double>(), 1.0, 1e-6);  // telescopes to J(all) = 1 when gts > 0
}

TEST(SegLoss, LovaszSoftmaxHandValueDependsOnSortOrder) {
  // target [1,0,1,0], p1 [0.9,0.6,0.3,0.2]. Class 1: errors [0.1,0.6,0.7,0.2] sorted
  // 0.7,0.6,0.2,0.1 with gt [1,0,0,1] -> 0.7/2 + 0.6/6 + 0.2/12 + 0.1/4 = 0.491667.
  // Class 0: errors identical, sorted gt [0,1,1,0] -> grad [1/3,1/3,1/3,0] -> 0.5.
  const double expect = 0.5 * (0.35 + 0.1 + 0.2 / 12 + 0.025 + 0.5);
  torch::Tensor p = probs_from_p1({0.9, 0.6, 0.3, 0.2});
  EXPECT_NEAR(lp::lovasz_softmax_loss(p, target({1, 0, 1, 0})).item<double>(), expect, 1e-6);
  // Without sorting (errors in pixel order [0.1,0.6,0.7,0.2], gt [1,0,1,0]) the class-1 term
  // would be 0.1*0.5 + 0.6*(1/6) + 0.7*(-1/12)... a different number: the order matters, and
  // permuting the pixels (same multiset of (error, gt) pairs) must not change the loss.
  torch::Tensor perm = torch::tensor({2, 0, 3, 1});
  torch::Tensor pp = p.index_select(3, perm);
  torch::Tensor yp = target({1, 0, 1, 0}).index_select(2, perm);
  EXPECT_NEAR(lp::lovasz_softmax_loss(pp, yp).item<double>(), expect, 1e-6);
  torch::Tensor unsorted_grad = lp::lovasz_grad(torch::tensor({1.f, 0.f, 1.f, 0.f}));
  const double unsorted =
      torch::dot(torch::tensor({0.1f, 0.6f, 0.7f, 0.2f}), unsorted_grad).item<double>();
  EXPECT_GT(std::abs(unsorted - (0.35 + 0.1 + 0.2 / 12 + 0.025)), 1e-2);
}

TEST(SegLoss, LovaszEqualsJaccardLossOnHardPredictions) {
  // The Lovasz extension agrees with 1 - IoU at the cube's vertices: pred [1,1,0,0] vs
  // gt [1,0,1,0] has IoU 1/3 for both classes -> loss 2/3.
  torch::Tensor p = probs_from_p1({1, 1, 0, 0});
  EXPECT_NEAR(lp::lovasz_softmax_loss(p, target({1, 0, 1, 0})).item<double>(), 2.0 / 3, 1e-6);
  torch::Tensor perfect = probs_from_p1({1, 0, 1, 0});
  EXPECT_NEAR(lp::lovasz_softmax_loss(perfect, target({1, 0, 1, 0})).item<double>(), 0.0, 1e-7);
}

TEST(SegLoss, LovaszSkipsAbsentClass) {
  // No tip pixel: only class 0 counts. errors [0.9,0.6,0.3,0.2] all gt 1 -> grad 1/4 each ->
  // 0.5. Were the absent class included, it would add max error 0.9 -> mean 0.7.
  torch::Tensor p = probs_from_p1({0.9, 0.6, 0.3, 0.2});
  EXPECT_NEAR(lp::lovasz_softmax_loss(p, target({0, 0, 0, 0})).item<double>(), 0.5, 1e-6);
}

TEST(SegLoss, GdlClassWeightsSudre2017) {
  // w_l = 1/V_l^2: volumes (3, 1) -> (1/9, 1) -> normalised (0.1, 0.9).
  torch::Tensor w = lp::gdl_class_weights(torch::tensor({3.0f, 1.0f}));
  EXPECT_NEAR(w[0].item<double>(), 0.1, 1e-7);
  EXPECT_NEAR(w[1].item<double>(), 0.9, 1e-7);
  // Absent class: weight of the largest finite weight, not infinity.
  torch::Tensor wa = lp::gdl_class_weights(torch::tensor({4.0f, 0.0f}));
  EXPECT_TRUE(torch::isfinite(wa).all().item<bool>());
  EXPECT_NEAR(wa[0].item<double>(), 0.5, 1e-7);
  EXPECT_NEAR(wa[1].item<double>(), 0.5, 1e-7);
}

TEST(SegLoss, GeneralizedDiceHandValue) {
  // target [1,0,0,0], p1 [0.8,0.1,0.2,0.1]: w = (1/9, 1); class 1: inter 0.8, sum r+p 2.2;
  // class 0: inter 2.6, sum 5.8 -> 1 - 2(0.8 + 2.6/9)/(2.2 + 5.8/9) = 1 - 19.6/25.6 = 0.234375.
  torch::Tensor p = probs_from_p1({0.8, 0.1, 0.2, 0.1});
  EXPECT_NEAR(lp::generalized_dice_loss(p, target({1, 0, 0, 0})).item<double>(), 0.234375, 1e-5);
  // Absent tip class: w = (1/2, 1/2); inter0 = 2.0, sums 6 and 2 -> 1 - 2*1/4 = 0.5.
  torch::Tensor q = probs_from_p1({0.9, 0.6, 0.3, 0.2});
  EXPECT_NEAR(lp::generalized_dice_loss(q, target({0, 0, 0, 0})).item<double>(), 0.5, 1e-5);
  // Perfect prediction -> 0.
  EXPECT_NEAR(
      lp::generalized_dice_loss(probs_from_p1({1, 0, 0, 0}), target({1, 0, 0, 0})).item<double>(),
      0.0, 1e-6);
}

TEST(SegLoss, CombinedWeightsAreThePapers) {
  torch::manual_seed(3);
  torch::Tensor logits = torch::randn({2, 2, 4, 5});
  torch::Tensor y = torch::randint(0, 2, {2, 4, 5}, torch::kLong);
  const lp::SegLossTerms t = lp::seg_loss(logits, y);
  EXPECT_NEAR(
      t.total.item<double>(),
      0.1 * t.ce.item<double>() + 0.1 * t.lovasz.item<double>() + 0.8 * t.gdl.item<double>(), 1e-6);
}

TEST(SegLoss, GradientsFiniteAndMatchFiniteDifferences) {
  torch::manual_seed(7);
  torch::Tensor logits = torch::randn({2, 2, 3, 4}, torch::kDouble).requires_grad_(true);
  torch::Tensor y = torch::randint(0, 2, {2, 3, 4}, torch::kLong);
  y[1].fill_(0);  // one image without tip
  lp::SegLossTerms t = lp::seg_loss(logits, y);
  t.total.backward();
  torch::Tensor g = logits.grad();
  ASSERT_TRUE(torch::isfinite(g).all().item<bool>());
  ASSERT_GT(g.abs().max().item<double>(), 0.0);
  // Central differences: Lovasz is piecewise linear in the errors, so use a step small enough
  // not to change the sort order of random errors, and skip no element.
  const double h = 1e-6;
  torch::Tensor flat = logits.detach().clone().view({-1});
  for (int64_t i = 0; i < flat.numel(); ++i) {
    torch::Tensor a = flat.clone(), b = flat.clone();
    a[i] += h;
    b[i] -= h;
    const double fa = lp::seg_loss(a.view(logits.sizes()), y).total.item<double>();
    const double fb = lp::seg_loss(b.view(logits.sizes()), y).total.item<double>();
    EXPECT_NEAR((fa - fb) / (2 * h), g.view({-1})[i].item<double>(), 1e-5) << "element " << i;
  }
}

TEST(SegLoss, RejectsBadShapes) {
  torch::Tensor p = torch::rand({1, 2, 3, 3});
  EXPECT_THROW(lp::generalized_dice_loss(p, torch::zeros({1, 3, 4}, torch::kLong)),
               std::invalid_argument);
  EXPECT_THROW(lp::lovasz_softmax_loss(p, torch::zeros({1, 3, 3}, torch::kFloat)),
               std::invalid_argument);
}
