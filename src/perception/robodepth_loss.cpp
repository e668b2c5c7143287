#include "lapfov/perception/robodepth_loss.hpp"

#include <stdexcept>
#include <string>

#include "lapfov/perception/photometric.hpp"
#include "lapfov/perception/warp.hpp"

namespace lapfov::perception {

namespace F = torch::nn::functional;

RoboDepthLossTerms robodepth_loss(const std::vector<torch::Tensor>& depth_m,
                                  const torch::Tensor& target, const torch::Tensor& source,
                                  const torch::Tensor& K, const torch::Tensor& T_src_tgt,
                                  const RoboDepthLossOptions& options, const torch::Tensor& fov_tgt,
                                  const torch::Tensor& fov_src, const torch::Tensor& pixel_weight) {
  if (static_cast<int>(depth_m.size()) < options.num_scales)
    throw std::invalid_argument("robodepth_loss: fewer depth scales than options.num_scales");
  const int64_t H = target.size(2), W = target.size(3);
  if (pixel_weight.defined() &&
      (pixel_weight.dim() != 4 || pixel_weight.size(0) != target.size(0) ||
       pixel_weight.size(1) != 1 || pixel_weight.size(2) != H || pixel_weight.size(3) != W))
    throw std::invalid_argument("robodepth_loss: pixel_weight must be [B,1,H,W] like the target");
  RoboDepthLossTerms out;
  out.reconstruction = torch::zeros({}, target.options());
  out.smoothness = torch::zeros({}, target.options());
  for (int s = 0; s < options.num_scales; ++s) {
    const auto& d = depth_m[s];
    const auto d_full = (d.size(2) == H && d.size(3) == W)
                            ? d
                            : F::interpolate(d, F::InterpolateFuncOptions()
                                                    .size(std::vector<int64_t>{H, W})
                                                    .mode(torch::kBilinear)
                                                    .align_corners(false));
    // The source's image-circle mask travels through the same warp as a fourth channel.
    const bool fov = fov_src.defined();
    const auto w =
        warp_to_target(fov ? torch::cat({source, fov_src}, 1) : source, d_full, K, T_src_tgt);
    auto recon = fov ? w.image.narrow(1, 0, 3) : w.image;
    auto valid = w.valid;
    if (fov) valid = valid * (w.image.narrow(1, 3, 1) > 0.999).to(valid.dtype());
    if (fov_tgt.defined()) valid = valid * fov_tgt;
    if (options.brightness == "gain") {
      // One factor per pair, a constant for autograd (computed on detached tensors).
      const auto v = valid.detach();
      const auto num = (target.detach() * v).sum({1, 2, 3}, true);
      const auto den = (recon.detach() * v).sum({1, 2, 3}, true).clamp_min(1e-6);
      recon = recon * (num / den).clamp(0.5, 2.0);
    }
    const auto err = photometric_error(target, recon, options.alpha);
    const auto weighted = pixel_weight.defined() ? valid * pixel_weight : valid;
    out.reconstruction_sum.push_back((err * weighted).sum());
    out.reconstruction_weight.push_back(weighted.sum().detach());
    out.reconstruction = out.reconstruction + out.reconstruction_sum.back() /
                                                  out.reconstruction_weight.back().clamp_min(1.0);
    if (s == 0) {
      out.error_map = err;
      out.valid = valid;
    }
    // Edge-aware smoothness at this scale's own resolution, weighted 1/2^s (monodepth).
    const auto img_s =
        (s == 0) ? target
                 : F::interpolate(target, F::InterpolateFuncOptions()
                                              .size(std::vector<int64_t>{d.size(2), d.size(3)})
                                              .mode(torch::kArea));
    torch::Tensor map;
    if (options.smoothness_on == "depth") {
      map = d;
    } else {
      const auto inv = 1.0 / d;
      map = inv / (inv.mean({2, 3}, true) + 1e-7);
    }
    out.smoothness =
        out.smoothness + edge_aware_smoothness(map, img_s) / static_cast<double>(1 << s);
  }
  out.reconstruction = out.reconstruction / options.num_scales;
  out.smoothness = out.smoothness / options.num_scales;
  out.total = options.mu * out.reconstruction + options.lambda * out.smoothness;
  return out;
}

torch::Tensor tool_weight_map(const torch::Tensor& tool_mask, double weight, int dilate_px) {
  if (tool_mask.dim() != 4 || tool_mask.size(1) != 1)
    throw std::invalid_argument("tool_weight_map: tool_mask must be [B,1,H,W]");
  auto m = (tool_mask > 0).to(torch::kFloat32);
  if (dilate_px > 0)
    m = F::max_pool2d(m, F::MaxPool2dFuncOptions(2 * dilate_px + 1).stride(1).padding(dilate_px));
  return 1.0 + weight * m;
}

torch::Tensor jitter_colours(const torch::Tensor& images, double strength,
                             const torch::Tensor& uniforms) {
  if (images.dim() != 4 || images.size(1) != 3)
    throw std::invalid_argument("jitter_colours: images must be [B,3,H,W]");
  if (!(strength >= 0.0 && strength < 1.0))
    throw std::invalid_argument("jitter_colours: strength must be in [0, 1), got " +
                                std::to_string(strength));
  if (strength == 0.0) return images;
  const auto B = images.size(0);
  if (uniforms.defined() && (uniforms.dim() != 2 || uniforms.size(0) != B || uniforms.size(1) != 3))
    throw std::invalid_argument("jitter_colours: uniforms must be [B,3] like the images' batch");
  int k = 0;
  auto draw = [&] {
    const auto u = uniforms.defined()
                       ? uniforms.select(1, k++).to(images.options()).view({B, 1, 1, 1})
                       : torch::rand({B, 1, 1, 1}, images.options());
    return (1.0 - strength) + 2.0 * strength * u;
  };
  const auto b = draw(), c = draw(), s = draw();
  auto x = images * b;
  x = (x - x.mean({1, 2, 3}, true)) * c + x.mean({1, 2, 3}, true);
  const auto grey =
      (0.299 * x.select(1, 0) + 0.587 * x.select(1, 1) + 0.114 * x.select(1, 2)).unsqueeze(1);
  x = grey + (x - grey) * s;
  return x.clamp(0.0, 1.0);
}

}  // namespace lapfov::perception
