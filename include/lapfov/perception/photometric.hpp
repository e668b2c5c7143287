#pragma once
// Photometric terms of the RoboDepth loss (paper Eq. (4) and the smoothness term of Eq. (5)),
// as pure functions of tensors so they can be checked on hand-made cases.
#include <torch/torch.h>

namespace lapfov::perception {

/// Per-pixel SSIM with 3x3 average pooling (the paper's choice instead of a Gaussian window),
/// reflection-padded so the map has the input's size. x, y: [B,C,H,W] in [0,1] -> [B,C,H,W].
/// Constants C1 = 0.01^2, C2 = 0.03^2 (dynamic range 1).
torch::Tensor ssim_map(const torch::Tensor& x, const torch::Tensor& y);

/// Eq. (4) per pixel: alpha/2 * (1 - SSIM) + (1 - alpha) * |I - I'|, averaged over channels.
/// [B,C,H,W] x 2 -> [B,1,H,W].
torch::Tensor photometric_error(const torch::Tensor& target, const torch::Tensor& reconstructed,
                                double alpha = 0.85);

/// Edge-aware smoothness |dx D| exp(-|dx I|) + |dy D| exp(-|dy I|) (paper, after Eq. (5)), mean
/// over pixels; image gradients are averaged over colour channels. map [B,1,H,W], image
/// [B,3,H,W] at the same size -> scalar.
torch::Tensor edge_aware_smoothness(const torch::Tensor& map, const torch::Tensor& image);

}  // namespace lapfov::perception
