#pragma once
// The RoboDepth objective for one batch of (target, source) views, a pure function of tensors.
#include <vector>

#include <torch/torch.h>

#include "lapfov/perception/robodepth_train.hpp"

namespace lapfov::perception {

struct RoboDepthLossTerms {
  torch::Tensor total;           ///< Eq. (5), averaged over scales
  torch::Tensor reconstruction;  ///< mean over scales of the masked Eq. (4) error
  torch::Tensor smoothness;      ///< mean over scales of the edge-aware term
  torch::Tensor error_map;       ///< full-resolution Eq. (4) error of scale 0, [B,1,H,W]
  torch::Tensor valid;           ///< its in-view mask, [B,1,H,W]
  /// Per scale, L_re^s = reconstruction_sum[s] / max(1, reconstruction_weight[s]): the weighted
  /// error summed over the batch's valid pixels (differentiable) and the summed weight (a
  /// constant). Data-parallel training normalises each rank's sum by the weight summed over all
  /// ranks, so the ranks' losses add up to the global batch's exactly.
  std::vector<torch::Tensor> reconstruction_sum, reconstruction_weight;
};

/// depth_m: per scale s the target views' depth [B,1,H/2^s,W/2^s] [m] (scale 0 = full size).
/// Each is upsampled to full size before warping (monodepth2), so all scales are compared against
/// the full-resolution target. target, source: [B,3,H,W] in [0,1]; K: [B,3,3] or [3,3] at
/// full size; T_src_tgt: [B,4,4] or [4,4]. Pixels that project outside the source are masked.
/// fov_tgt / fov_src (optional, [B,1,H,W] in {0,1}): the scope's image circle in each view;
/// target pixels outside their circle or landing outside the source's circle are masked too
/// (the black border does not move with the scene and would otherwise pull towards zero motion).
/// pixel_weight (optional, [B,1,H,W] >= 0): L_re becomes the weighted mean of Eq. (4) over the
/// valid pixels (tool_weight_map); undefined = every valid pixel counts once (the paper).
RoboDepthLossTerms robodepth_loss(const std::vector<torch::Tensor>& depth_m,
                                  const torch::Tensor& target, const torch::Tensor& source,
                                  const torch::Tensor& K, const torch::Tensor& T_src_tgt,
                                  const RoboDepthLossOptions& options,
                                  const torch::Tensor& fov_tgt = {},
                                  const torch::Tensor& fov_src = {},
                                  const torch::Tensor& pixel_weight = {});

/// The per-pixel weight of RoboDepthLossOptions::tool_weight: 1 + weight on pixels within
/// dilate_px (a square of side 2*dilate_px+1) of a nonzero pixel of tool_mask [B,1,H,W], 1
/// elsewhere. Throws std::invalid_argument for another shape.
torch::Tensor tool_weight_map(const torch::Tensor& tool_mask, double weight, int dilate_px);

/// Photometric augmentation of the network's input only (monodepth2 practice; the loss still
/// compares the un-jittered images): per image, brightness x b, contrast about the image mean x c
/// and saturation about the grey value x s, with b, c, s drawn from U[1 - strength, 1 + strength]
/// by torch's generator, then clamped to [0, 1]. images [B,3,H,W]; strength in [0, 1) (0 returns
/// the input). `uniforms` [B,3] in [0,1) (optional) are the draws for (b, c, s) of each image
/// instead of torch's generator (the trainer draws them per sample). Throws
/// std::invalid_argument for other shapes or strengths.
torch::Tensor jitter_colours(const torch::Tensor& images, double strength,
                             const torch::Tensor& uniforms = {});

}  // namespace lapfov::perception
