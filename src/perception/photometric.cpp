#include "lapfov/perception/photometric.hpp"

namespace lapfov::perception {

namespace F = torch::nn::functional;

torch::Tensor ssim_map(const torch::Tensor& x, const torch::Tensor& y) {
  constexpr double kC1 = 0.01 * 0.01;
  constexpr double kC2 = 0.03 * 0.03;
  const auto pad = F::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReflect);
  const auto xp = F::pad(x, pad);
  const auto yp = F::pad(y, pad);
  auto pool = [](const torch::Tensor& t) { return torch::avg_pool2d(t, 3, 1); };
  const auto mu_x = pool(xp);
  const auto mu_y = pool(yp);
  const auto sigma_x = pool(xp * xp) - mu_x * mu_x;
  const auto sigma_y = pool(yp * yp) - mu_y * mu_y;
  const auto sigma_xy = pool(xp * yp) - mu_x * mu_y;
  const auto num = (2 * mu_x * mu_y + kC1) * (2 * sigma_xy + kC2);
  const auto den = (mu_x * mu_x + mu_y * mu_y + kC1) * (sigma_x + sigma_y + kC2);
  return num / den;
}

torch::Tensor photometric_error(const torch::Tensor& target, const torch::Tensor& reconstructed,
                                double alpha) {
  const auto l1 = (target - reconstructed).abs().mean(1, true);
  // (1 - SSIM) lies in [0, 2]; clamping only removes round-off outside that range.
  const auto dssim = (1.0 - ssim_map(target, reconstructed)).clamp(0.0, 2.0).mean(1, true);
  return alpha / 2.0 * dssim + (1.0 - alpha) * l1;
}

torch::Tensor edge_aware_smoothness(const torch::Tensor& map, const torch::Tensor& image) {
  using torch::indexing::Slice;
  const auto dx_map = (map.index({Slice(), Slice(), Slice(), Slice(0, -1)}) -
                       map.index({Slice(), Slice(), Slice(), Slice(1, torch::indexing::None)}))
                          .abs();
  const auto dy_map = (map.index({Slice(), Slice(), Slice(0, -1), Slice()}) -
                       map.index({Slice(), Slice(), Slice(1, torch::indexing::None), Slice()}))
                          .abs();
  const auto dx_img = (image.index({Slice(), Slice(), Slice(), Slice(0, -1)}) -
                       image.index({Slice(), Slice(), Slice(), Slice(1, torch::indexing::None)}))
                          .abs()
                          .mean(1, true);
  const auto dy_img = (image.index({Slice(), Slice(), Slice(0, -1), Slice()}) -
                       image.index({Slice(), Slice(), Slice(1, torch::indexing::None), Slice()}))
                          .abs()
                          .mean(1, true);
  return (dx_map * torch::exp(-dx_img)).mean() + (dy_map * torch::exp(-dy_img)).mean();
}

}  // namespace lapfov::perception
