#include "lapfov/perception/warp.hpp"

#include <stdexcept>

namespace lapfov::perception {

namespace F = torch::nn::functional;

WarpResult warp_to_target(const torch::Tensor& image_src, const torch::Tensor& depth_tgt_m,
                          const torch::Tensor& K, const torch::Tensor& T_src_tgt) {
  if (image_src.dim() != 4 || depth_tgt_m.dim() != 4 || depth_tgt_m.size(1) != 1)
    throw std::invalid_argument("warp_to_target: expected image [B,C,H,W] and depth [B,1,H,W]");
  const int64_t B = depth_tgt_m.size(0), H = depth_tgt_m.size(2), W = depth_tgt_m.size(3);
  const auto opts = depth_tgt_m.options();
  const auto Kb = (K.dim() == 2 ? K.unsqueeze(0) : K).to(opts).expand({B, 3, 3});
  const auto Tb =
      (T_src_tgt.dim() == 2 ? T_src_tgt.unsqueeze(0) : T_src_tgt).to(opts).expand({B, 4, 4});

  // Homogeneous pixel grid p = (u, v, 1), u along width.
  const auto v = torch::arange(H, opts).view({H, 1}).expand({H, W});
  const auto u = torch::arange(W, opts).view({1, W}).expand({H, W});
  const auto pix = torch::stack({u, v, torch::ones_like(u)}, 0).view({1, 3, H * W});

  // Eq. (2): X_tgt = D * K^-1 p ; X_src = R X_tgt + t ; p_src ~ K X_src.
  const auto rays = torch::matmul(torch::inverse(Kb), pix);  // [B,3,HW]
  const auto X_tgt = rays * depth_tgt_m.view({B, 1, H * W});
  const auto R = Tb.narrow(1, 0, 3).narrow(2, 0, 3);
  const auto t = Tb.narrow(1, 0, 3).narrow(2, 3, 1);
  const auto X_src = torch::matmul(R, X_tgt) + t;
  const auto proj = torch::matmul(Kb, X_src);
  const auto z = proj.narrow(1, 2, 1);
  constexpr double kMinZ = 1e-6;
  const auto uv = proj.narrow(1, 0, 2) / z.clamp_min(kMinZ);  // [B,2,HW]

  const auto us = uv.narrow(1, 0, 1), vs = uv.narrow(1, 1, 1);
  const auto in_front = z > kMinZ;
  // A hair of tolerance so round-off does not drop the border pixels of an identity warp.
  constexpr double kTolPx = 1e-3;
  const auto inside =
      (us >= -kTolPx) & (us <= W - 1 + kTolPx) & (vs >= -kTolPx) & (vs <= H - 1 + kTolPx);
  const auto valid = (in_front & inside).to(opts.dtype()).view({B, 1, H, W});

  // grid_sample with align_corners=true maps -1/+1 to the centres of the border pixels.
  const auto gx = us / ((W - 1) / 2.0) - 1.0;
  const auto gy = vs / ((H - 1) / 2.0) - 1.0;
  const auto grid = torch::cat({gx, gy}, 1).view({B, 2, H, W}).permute({0, 2, 3, 1});
  const auto sampled = F::grid_sample(image_src, grid,
                                      F::GridSampleFuncOptions()
                                          .mode(torch::kBilinear)
                                          .padding_mode(torch::kBorder)
                                          .align_corners(true));
  return {sampled, valid, uv.view({B, 2, H, W}).permute({0, 2, 3, 1})};
}

namespace {
template <int N>
torch::Tensor square_to_tensor(const Eigen::Matrix<double, N, N>& M) {
  auto out = torch::empty({N, N}, torch::kFloat32);
  auto a = out.accessor<float, 2>();
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) a[r][c] = static_cast<float>(M(r, c));
  return out;
}
}  // namespace

torch::Tensor to_tensor(const Eigen::Matrix4d& T) {
  return square_to_tensor<4>(T);
}
torch::Tensor to_tensor(const Eigen::Matrix3d& K) {
  return square_to_tensor<3>(K);
}

Eigen::Matrix3d scale_intrinsics(const Eigen::Matrix3d& K, int width, int height, int new_width,
                                 int new_height) {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  Eigen::Matrix3d Ks = K;
  Ks(0, 0) *= sx;
  Ks(0, 1) *= sx;
  Ks(1, 1) *= sy;
  Ks(0, 2) = (K(0, 2) + 0.5) * sx - 0.5;
  Ks(1, 2) = (K(1, 2) + 0.5) * sy - 0.5;
  return Ks;
}

Eigen::Matrix3d mirror_intrinsics(const Eigen::Matrix3d& K, int width) {
  Eigen::Matrix3d Km = K;
  Km(0, 1) = -K(0, 1);
  Km(0, 2) = (width - 1) - K(0, 2);
  return Km;
}

Eigen::Matrix4d mirror_pose(const Eigen::Matrix4d& T_src_tgt) {
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 0) = -1.0;
  return F * T_src_tgt * F;
}

}  // namespace lapfov::perception
