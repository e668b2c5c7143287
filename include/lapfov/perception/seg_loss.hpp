#pragma once
// Tip-segmentation loss (paper Eq. 1): w1*CE + w2*Lovasz-softmax + w3*Generalized Dice, with
// (w1, w2, w3) = (0.1, 0.1, 0.8) (SPEC §6). Pure functions of tensors so each term is tested on
// hand-made cases. Shapes: logits/probs [B,C,H,W] float, target [B,H,W] int64 in [0,C).
#include <torch/torch.h>

namespace lapfov::perception {

struct SegLossWeights {
  double ce = 0.1, lovasz = 0.1, gdl = 0.8;
  void validate() const;  ///< all >= 0, sum > 0
};

struct SegLossTerms {
  torch::Tensor total, ce, lovasz, gdl;  ///< scalars
};

/// Mean pixel-wise cross entropy of softmax(logits).
torch::Tensor seg_cross_entropy(const torch::Tensor& logits, const torch::Tensor& target);

/// Gradient of the Lovasz extension of the Jaccard loss w.r.t. sorted errors (Berman et al. 2018,
/// Alg. 1): `gt_sorted` is the 0/1 ground truth of one class, ordered by decreasing error.
torch::Tensor lovasz_grad(const torch::Tensor& gt_sorted);

/// Lovasz-softmax over all pixels of the batch (Berman et al. 2018, Eq. 8, "present" classes):
/// for each class c that occurs in `target`, errors |1[y=c] - p_c| are sorted in decreasing order
/// and dotted with lovasz_grad; the loss is the mean over the present classes. A class absent from
/// the target is skipped (its Jaccard index is undefined).
torch::Tensor lovasz_softmax_loss(const torch::Tensor& probs, const torch::Tensor& target);

/// Sudre et al. 2017 class weights w_l = 1 / (sum_n r_ln)^2 from the per-class reference volumes
/// `ref_volume` [C]. A class with zero volume would get an infinite weight; it gets the largest
/// finite weight instead (as MONAI does), so false positives of an absent class still cost.
/// Returned normalised to sum 1 (the loss is invariant to a common scale of the weights).
torch::Tensor gdl_class_weights(const torch::Tensor& ref_volume);

/// Generalized Dice loss (Sudre et al. 2017, Eq. 1) over the whole batch:
/// 1 - (2 sum_l w_l sum_n r_ln p_ln + s) / (sum_l w_l sum_n (r_ln + p_ln) + s), s = `smooth`.
torch::Tensor generalized_dice_loss(const torch::Tensor& probs, const torch::Tensor& target,
                                    double smooth = 1e-5);

/// The combined loss of paper Eq. 1 from logits.
SegLossTerms seg_loss(const torch::Tensor& logits, const torch::Tensor& target,
                      const SegLossWeights& w = {});

}  // namespace lapfov::perception
