#pragma once
// View synthesis with known camera poses, the core of RoboDepth (paper Eq. (2)):
//   p_src ~ K * T_src_tgt * D_tgt(p) * K^-1 * p,   T_src_tgt = inv(T_base_cam_src) * T_base_cam_tgt
// every target pixel p is back-projected with its depth, moved into the source camera, projected
// and the source image is sampled there bilinearly, which reconstructs the target image.
//
//   auto w = lapfov::perception::warp_to_target(I_m, D_n, K, T_m_n);   // reconstructs I_n
//   auto err = photometric_error(I_n, w.image) * w.valid;
#include <torch/torch.h>
#include <Eigen/Core>

namespace lapfov::perception {

struct WarpResult {
  torch::Tensor image;   ///< source sampled at the projected pixels, [B,C,H,W]
  torch::Tensor valid;   ///< 1 where the projection is in front of the camera and inside the
                         ///< source image, else 0; [B,1,H,W] float
  torch::Tensor uv_src;  ///< projected source pixel coordinates [B,H,W,2] (u, v) [px]
};

/// image_src [B,C,H,W]; depth_tgt_m [B,1,H,W] z-depth of the target view [m]; K [B,3,3] or [3,3]
/// intrinsics of this resolution [px]; T_src_tgt [B,4,4] or [4,4] (float tensors on the same
/// device). Differentiable in image_src, depth_tgt_m and T_src_tgt.
WarpResult warp_to_target(const torch::Tensor& image_src, const torch::Tensor& depth_tgt_m,
                          const torch::Tensor& K, const torch::Tensor& T_src_tgt);

/// Eigen -> float tensor helpers for poses and intrinsics.
torch::Tensor to_tensor(const Eigen::Matrix4d& T);
torch::Tensor to_tensor(const Eigen::Matrix3d& K);

/// Intrinsics of an image resized from (width, height) to (new_width, new_height): pixel centres
/// map as u' = (u + 0.5) * sx - 0.5.
Eigen::Matrix3d scale_intrinsics(const Eigen::Matrix3d& K, int width, int height, int new_width,
                                 int new_height);

/// Horizontal mirroring of a pair for training augmentation. Flipping both images left-right is
/// the view of the mirrored scene X' = F X, F = diag(-1, 1, 1), so the intrinsics become
/// cx' = (width - 1) - cx (and the skew changes sign) and the relative pose F T F, so that
///   warp(flip(I), flip(D), mirror_intrinsics(K), mirror_pose(T)) == flip(warp(I, D, K, T)).
Eigen::Matrix3d mirror_intrinsics(const Eigen::Matrix3d& K, int width);
Eigen::Matrix4d mirror_pose(const Eigen::Matrix4d& T_src_tgt);

}  // namespace lapfov::perception
