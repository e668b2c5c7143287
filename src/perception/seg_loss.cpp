#include "lapfov/perception/seg_loss.hpp"

#include <stdexcept>

namespace lapfov::perception {

void SegLossWeights::validate() const {
  if (ce < 0 || lovasz < 0 || gdl < 0 || ce + lovasz + gdl <= 0)
    throw std::invalid_argument("seg loss weights must be >= 0 with a positive sum");
}

namespace {
void check_shapes(const torch::Tensor& x, const torch::Tensor& target, const char* fn) {
  if (x.dim() != 4 || target.dim() != 3 || x.size(0) != target.size(0) ||
      x.size(2) != target.size(1) || x.size(3) != target.size(2))
    throw std::invalid_argument(std::string(fn) + ": need [B,C,H,W] input and [B,H,W] target");
  if (target.scalar_type() != torch::kLong)
    throw std::invalid_argument(std::string(fn) + ": target must be int64");
}

torch::Tensor one_hot_nchw(const torch::Tensor& target, int64_t C, c10::ScalarType dtype) {
  return torch::one_hot(target, C).permute({0, 3, 1, 2}).to(dtype);
}
}  // namespace

torch::Tensor seg_cross_entropy(const torch::Tensor& logits, const torch::Tensor& target) {
  check_shapes(logits, target, "seg_cross_entropy");
  return torch::nn::functional::cross_entropy(logits, target);
}

torch::Tensor lovasz_grad(const torch::Tensor& gt_sorted) {
  const torch::Tensor g = gt_sorted.is_floating_point() ? gt_sorted : gt_sorted.to(torch::kFloat);
  const torch::Tensor gts = g.sum();
  const torch::Tensor intersection = gts - g.cumsum(0);
  const torch::Tensor uni = gts + (1.0 - g).cumsum(0);
  torch::Tensor jaccard = 1.0 - intersection / uni;
  const int64_t p = g.size(0);
  if (p > 1) {
    // Discrete derivative: grad_i = J_i - J_{i-1}.
    jaccard =
        torch::cat({jaccard.slice(0, 0, 1), jaccard.slice(0, 1, p) - jaccard.slice(0, 0, p - 1)});
  }
  return jaccard;
}

torch::Tensor lovasz_softmax_loss(const torch::Tensor& probs, const torch::Tensor& target) {
  check_shapes(probs, target, "lovasz_softmax_loss");
  const int64_t C = probs.size(1);
  const torch::Tensor p = probs.permute({0, 2, 3, 1}).reshape({-1, C});
  const torch::Tensor y = target.reshape({-1});
  std::vector<torch::Tensor> losses;
  for (int64_t c = 0; c < C; ++c) {
    const torch::Tensor fg = (y == c).to(p.scalar_type());
    if (fg.sum().item<float>() == 0.0f) continue;
    const torch::Tensor errors = (fg - p.select(1, c)).abs();
    auto sorted = torch::sort(errors, /*dim=*/0, /*descending=*/true);
    const torch::Tensor errors_sorted = std::get<0>(sorted);
    const torch::Tensor fg_sorted = fg.index_select(0, std::get<1>(sorted));
    losses.push_back(torch::dot(errors_sorted, lovasz_grad(fg_sorted)));
  }
  if (losses.empty()) return probs.sum() * 0.0;
  return torch::stack(losses).mean();
}

torch::Tensor gdl_class_weights(const torch::Tensor& ref_volume) {
  const torch::Tensor v =
      ref_volume.is_floating_point() ? ref_volume : ref_volume.to(torch::kFloat);
  torch::Tensor w = 1.0 / (v * v);
  const torch::Tensor inf = torch::isinf(w);
  w = w.masked_fill(inf, 0.0);
  const torch::Tensor wmax = w.max();
  w = w + inf.to(w.scalar_type()) * wmax;
  // GDL is invariant to a common scale of w; normalising to sum 1 keeps the smoothing term small
  // relative to the sums (raw 1/V^2 weights of a 320x256 batch are ~1e-10).
  return w / w.sum().clamp_min(1e-30);
}

torch::Tensor generalized_dice_loss(const torch::Tensor& probs, const torch::Tensor& target,
                                    double smooth) {
  check_shapes(probs, target, "generalized_dice_loss");
  const torch::Tensor r = one_hot_nchw(target, probs.size(1), probs.scalar_type());
  const std::vector<int64_t> dims = {0, 2, 3};
  const torch::Tensor w = gdl_class_weights(r.sum(dims)).detach();
  const torch::Tensor inter = (r * probs).sum(dims);
  const torch::Tensor denom = (r + probs).sum(dims);
  return 1.0 - (2.0 * (w * inter).sum() + smooth) / ((w * denom).sum() + smooth);
}

SegLossTerms seg_loss(const torch::Tensor& logits, const torch::Tensor& target,
                      const SegLossWeights& w) {
  SegLossTerms t;
  const torch::Tensor probs = torch::softmax(logits, 1);
  t.ce = seg_cross_entropy(logits, target);
  t.lovasz = lovasz_softmax_loss(probs, target);
  t.gdl = generalized_dice_loss(probs, target);
  t.total = w.ce * t.ce + w.lovasz * t.lovasz + w.gdl * t.gdl;
  return t;
}

}  // namespace lapfov::perception
