#include "lapfov/perception/unet11.hpp"

#include <cmath>
#include <stdexcept>

namespace lapfov::perception {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

void UNet11Options::validate() const {
  if (!(width_mult() > 0.0) || num_filters() < 1)
    throw std::invalid_argument(
        "UNet11: width_mult must give at least one decoder filter (>= 1/32)");
  if (num_classes() < 2) throw std::invalid_argument("UNet11: num_classes must be >= 2");
}

int64_t UNet11Options::enc_channels(int k) const {
  static constexpr int kVgg[5] = {64, 128, 256, 512, 512};
  return std::max<int64_t>(1, std::llround(kVgg[k] * width_mult()));
}

int64_t UNet11Options::num_filters() const {
  return std::llround(32 * width_mult());
}

ConvReluImpl::ConvReluImpl(int64_t in, int64_t out, bool batch_norm) {
  // Bias is redundant in front of BatchNorm.
  conv_ = register_module("conv",
                          nn::Conv2d(nn::Conv2dOptions(in, out, 3).padding(1).bias(!batch_norm)));
  if (batch_norm) bn_ = register_module("bn", nn::BatchNorm2d(out));
}

torch::Tensor ConvReluImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = conv_->forward(x);
  if (bn_) y = bn_->forward(y);
  return torch::relu(y);
}

DecoderBlockImpl::DecoderBlockImpl(int64_t in, int64_t mid, int64_t out, bool batch_norm) {
  conv_relu_ = register_module("conv_relu", ConvRelu(in, mid, batch_norm));
  up_ = register_module(
      "up", nn::ConvTranspose2d(
                nn::ConvTranspose2dOptions(mid, out, 3).stride(2).padding(1).output_padding(1)));
}

torch::Tensor DecoderBlockImpl::forward(const torch::Tensor& x) {
  return torch::relu(up_->forward(conv_relu_->forward(x)));
}

UNet11Impl::UNet11Impl(UNet11Options opt) : opt_(opt) {
  opt_.validate();
  const bool bn = opt_.batch_norm();
  const int64_t c0 = opt_.enc_channels(0), c1 = opt_.enc_channels(1), c2 = opt_.enc_channels(2),
                c3 = opt_.enc_channels(3), c4 = opt_.enc_channels(4), nf = opt_.num_filters();
  mean_ = register_buffer("mean", torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1}));
  std_ = register_buffer("std", torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1}));
  conv1_ = register_module("conv1", ConvRelu(3, c0, bn));
  conv2_ = register_module("conv2", ConvRelu(c0, c1, bn));
  conv3s_ = register_module("conv3s", ConvRelu(c1, c2, bn));
  conv3_ = register_module("conv3", ConvRelu(c2, c2, bn));
  conv4s_ = register_module("conv4s", ConvRelu(c2, c3, bn));
  conv4_ = register_module("conv4", ConvRelu(c3, c3, bn));
  conv5s_ = register_module("conv5s", ConvRelu(c3, c4, bn));
  conv5_ = register_module("conv5", ConvRelu(c4, c4, bn));
  // TernausNet-11: center(512,512,256) dec5(768,512,256) dec4(768,512,128) dec3(384,256,64)
  // dec2(192,128,32) dec1 ConvRelu(96,32), in units of num_filters = 32 at full width.
  center_ = register_module("center", DecoderBlock(c4, nf * 16, nf * 8, bn));
  dec5_ = register_module("dec5", DecoderBlock(nf * 8 + c4, nf * 16, nf * 8, bn));
  dec4_ = register_module("dec4", DecoderBlock(nf * 8 + c3, nf * 16, nf * 4, bn));
  dec3_ = register_module("dec3", DecoderBlock(nf * 4 + c2, nf * 8, nf * 2, bn));
  dec2_ = register_module("dec2", DecoderBlock(nf * 2 + c1, nf * 4, nf, bn));
  dec1_ = register_module("dec1", ConvRelu(nf + c0, nf, bn));
  final_ = register_module("final", nn::Conv2d(nn::Conv2dOptions(nf, opt_.num_classes(), 1)));
}

torch::Tensor UNet11Impl::forward(torch::Tensor x) {
  x = (x - mean_) / std_;
  auto pool = [](const torch::Tensor& t) { return F::max_pool2d(t, F::MaxPool2dFuncOptions(2)); };
  const torch::Tensor e1 = conv1_->forward(x);
  const torch::Tensor e2 = conv2_->forward(pool(e1));
  const torch::Tensor e3 = conv3_->forward(conv3s_->forward(pool(e2)));
  const torch::Tensor e4 = conv4_->forward(conv4s_->forward(pool(e3)));
  const torch::Tensor e5 = conv5_->forward(conv5s_->forward(pool(e4)));
  const torch::Tensor c = center_->forward(pool(e5));
  const torch::Tensor d5 = dec5_->forward(torch::cat({c, e5}, 1));
  const torch::Tensor d4 = dec4_->forward(torch::cat({d5, e4}, 1));
  const torch::Tensor d3 = dec3_->forward(torch::cat({d4, e3}, 1));
  const torch::Tensor d2 = dec2_->forward(torch::cat({d3, e2}, 1));
  const torch::Tensor d1 = dec1_->forward(torch::cat({d2, e1}, 1));
  return final_->forward(d1);
}

}  // namespace lapfov::perception
