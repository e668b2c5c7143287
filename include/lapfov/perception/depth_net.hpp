#pragma once
// RoboDepth's disparity network (paper §II-A.2, SPEC §7): a ResNet-18-style encoder and a
// monodepth2-style decoder with skip connections that emits a sigmoid disparity map at four scales
// {1, 1/2, 1/4, 1/8}. Disparity maps to metric depth with the paper's Eq. (1):
//   D = Dmin * Dmax / (Dmin + (Dmax - Dmin) * disp).
//
//   lapfov::perception::DepthNet net(lapfov::perception::DepthNetOptions{});
//   auto disps = net->forward(rgb01);                 // rgb01: [B,3,H,W] in [0,1], H,W % 32 == 0
//   auto depth_m = lapfov::perception::disp_to_depth(disps[0], 0.01, 1.0);
#include <string>
#include <vector>

#include <torch/torch.h>

#include "lapfov/perception/depth_net_options.hpp"

namespace lapfov::perception {

/// Disparity in [0,1] -> depth [m], Eq. (1). Works on tensors of any shape.
torch::Tensor disp_to_depth(const torch::Tensor& disp, double min_depth_m, double max_depth_m);
/// Inverse of disp_to_depth (used for bias initialisation and tests).
double depth_to_disp(double depth_m, double min_depth_m, double max_depth_m);

struct BasicBlockImpl : torch::nn::Module {
  BasicBlockImpl(int in_ch, int out_ch, int stride);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, down{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr}, down_bn{nullptr};
};
TORCH_MODULE(BasicBlock);

struct DepthNetImpl : torch::nn::Module {
  explicit DepthNetImpl(const DepthNetOptions& options);
  /// rgb01 [B,3,H,W] in [0,1] -> disparities at scales 0..3, [B,1,H/2^s,W/2^s], in (0,1).
  /// ImageNet-style normalisation happens inside, so callers pass raw RGB (SPEC §3).
  std::vector<torch::Tensor> forward(const torch::Tensor& rgb01);
  /// Metric depth at full resolution [B,1,H,W] [m] (what the exported model returns).
  torch::Tensor forward_depth(const torch::Tensor& rgb01);

  const DepthNetOptions& options() const { return options_; }

 private:
  DepthNetOptions options_;
  torch::nn::Conv2d stem_conv{nullptr};
  torch::nn::BatchNorm2d stem_bn{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr}, layer4{nullptr};
  // Decoder: per level i (4..0) an up-conv before the 2x upsampling and a fuse-conv after
  // concatenating the encoder skip (monodepth2 layout).
  std::vector<torch::nn::Conv2d> upconv0_, upconv1_;
  std::vector<torch::nn::Conv2d> dispconv_;
};
TORCH_MODULE(DepthNet);

/// Saves a TorchScript file whose forward maps raw RGB [B,3,H,W] in [0,1] to metric depth
/// [B,1,H,W] [m], traced with LibTorch's C++ tracer at `height` x `width` (SPEC §3). The network
/// is fully convolutional, so the trace holds for any H, W that are multiples of 32, but it is
/// only meaningful at the training resolution recorded in the model card.
void export_depth_torchscript(DepthNet& net, int height, int width, const std::string& path);

/// Weight averaging for training: avg <- decay * avg + (1 - decay) * live over the parameters and
/// floating-point buffers (BatchNorm running statistics); integer buffers are copied. decay 0
/// copies live into avg. Both modules must have the same structure (throws std::invalid_argument).
void ema_update(torch::nn::Module& avg, const torch::nn::Module& live, double decay);

}  // namespace lapfov::perception
