#pragma once
// UNet11: U-Net with a VGG11 encoder and the TernausNet-11 decoder (Iglovikov & Shvets 2018),
// the tip segmenter of paper §II-A.1. Channel counts are the TernausNet ones times a width
// multiplier (1 = 64..512 encoder channels, 32 decoder filters), so the CPU profile can train a
// 1/8-width copy here. No ImageNet weights: trained from scratch.
//
//   lapfov::perception::UNet11 net(lapfov::perception::UNet11Options{}.width_mult(0.125));
//   torch::Tensor logits = net->forward(rgb01);   // [B,3,H,W] in [0,1] -> [B,2,H,W]
//
// H and W must be multiples of 32 (five 2x poolings). The ImageNet mean/std normalisation is a
// pair of buffers inside the module, so exported TorchScript takes raw RGB in [0,1] (SPEC §3).
#include <torch/torch.h>

namespace lapfov::perception {

struct UNet11Options {
  TORCH_ARG(double, width_mult) = 1.0;
  TORCH_ARG(bool, batch_norm) = false;
  TORCH_ARG(int64_t, num_classes) = 2;

 public:
  /// Throws std::invalid_argument for a width giving < 1 channel or num_classes < 2.
  void validate() const;
  /// Channels of the k-th VGG stage (k = 0..4 -> 64,128,256,512,512 times width_mult).
  int64_t enc_channels(int k) const;
  /// TernausNet's num_filters (32 times width_mult).
  int64_t num_filters() const;
};

/// conv3x3 (+ BatchNorm) + ReLU.
class ConvReluImpl : public torch::nn::Module {
 public:
  ConvReluImpl(int64_t in, int64_t out, bool batch_norm);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv_{nullptr};
  torch::nn::BatchNorm2d bn_{nullptr};
};
TORCH_MODULE(ConvRelu);

/// TernausNet DecoderBlock: ConvRelu(in, mid) then a stride-2 3x3 transposed conv to `out`, ReLU.
class DecoderBlockImpl : public torch::nn::Module {
 public:
  DecoderBlockImpl(int64_t in, int64_t mid, int64_t out, bool batch_norm);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  ConvRelu conv_relu_{nullptr};
  torch::nn::ConvTranspose2d up_{nullptr};
};
TORCH_MODULE(DecoderBlock);

class UNet11Impl : public torch::nn::Module {
 public:
  explicit UNet11Impl(UNet11Options opt = {});
  /// `x`: [B,3,H,W] RGB in [0,1]; returns logits [B,num_classes,H,W].
  torch::Tensor forward(torch::Tensor x);
  const UNet11Options& options() const { return opt_; }

 private:
  UNet11Options opt_;
  torch::Tensor mean_, std_;
  ConvRelu conv1_{nullptr}, conv2_{nullptr}, conv3s_{nullptr}, conv3_{nullptr}, conv4s_{nullptr},
      conv4_{nullptr}, conv5s_{nullptr}, conv5_{nullptr}, dec1_{nullptr};
  DecoderBlock center_{nullptr}, dec5_{nullptr}, dec4_{nullptr}, dec3_{nullptr}, dec2_{nullptr};
  torch::nn::Conv2d final_{nullptr};
};
TORCH_MODULE(UNet11);

}  // namespace lapfov::perception
