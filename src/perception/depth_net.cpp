#include "lapfov/perception/depth_net.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "lapfov/perception/model_io.hpp"

namespace lapfov::perception {

namespace nn = torch::nn;

void DepthNetOptions::check_input_size(int width, int height, const char* what) {
  if (width < kMinSide || height < kMinSide || width % kStride || height % kStride)
    throw std::invalid_argument(std::string(what) + " must be multiples of " +
                                std::to_string(kStride) + ", at least " + std::to_string(kMinSide) +
                                ", got " + std::to_string(width) + "x" + std::to_string(height) +
                                " (width x height)");
}

void DepthNetOptions::validate() const {
  if (!(width_mult > 0.0) || width_mult > 4.0)
    throw std::invalid_argument("DepthNetOptions.width_mult must be in (0, 4], got " +
                                std::to_string(width_mult));
  if (!(min_depth_m > 0.0) || !(max_depth_m > min_depth_m))
    throw std::invalid_argument("DepthNetOptions: need 0 < min_depth_m < max_depth_m, got " +
                                std::to_string(min_depth_m) + ", " + std::to_string(max_depth_m));
  if (init_depth_m != 0.0 && !(init_depth_m > min_depth_m && init_depth_m < max_depth_m))
    throw std::invalid_argument("DepthNetOptions.init_depth_m must be 0 or inside (Dmin, Dmax)");
}

static int scaled(int base, double mult) {
  return std::max(4, static_cast<int>(std::lround(base * mult)));
}

std::vector<int> DepthNetOptions::encoder_channels() const {
  std::vector<int> c;
  for (int b : {64, 64, 128, 256, 512}) c.push_back(scaled(b, width_mult));
  return c;
}

std::vector<int> DepthNetOptions::decoder_channels() const {
  std::vector<int> c;
  for (int b : {16, 32, 64, 128, 256}) c.push_back(scaled(b, width_mult));
  return c;
}

torch::Tensor disp_to_depth(const torch::Tensor& disp, double min_depth_m, double max_depth_m) {
  // Eq. (1): D = Dmin*Dmax / (Dmin + (Dmax - Dmin) * disp); disp=1 -> Dmin, disp=0 -> Dmax.
  return (min_depth_m * max_depth_m) / (min_depth_m + (max_depth_m - min_depth_m) * disp);
}

double depth_to_disp(double depth_m, double min_depth_m, double max_depth_m) {
  return (min_depth_m * max_depth_m / depth_m - min_depth_m) / (max_depth_m - min_depth_m);
}

static nn::Conv2d conv(int in, int out, int k, int stride, bool bias, bool reflect) {
  auto o = nn::Conv2dOptions(in, out, k).stride(stride).padding(k / 2).bias(bias);
  if (reflect) o.padding_mode(torch::kReflect);
  return nn::Conv2d(o);
}

BasicBlockImpl::BasicBlockImpl(int in_ch, int out_ch, int stride) {
  conv1 = register_module("conv1", conv(in_ch, out_ch, 3, stride, false, false));
  bn1 = register_module("bn1", nn::BatchNorm2d(out_ch));
  conv2 = register_module("conv2", conv(out_ch, out_ch, 3, 1, false, false));
  bn2 = register_module("bn2", nn::BatchNorm2d(out_ch));
  if (stride != 1 || in_ch != out_ch) {
    down = register_module("down", conv(in_ch, out_ch, 1, stride, false, false));
    down_bn = register_module("down_bn", nn::BatchNorm2d(out_ch));
  }
}

torch::Tensor BasicBlockImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(bn1(conv1(x)));
  y = bn2(conv2(y));
  auto skip = down ? down_bn(down(x)) : x;
  return torch::relu(y + skip);
}

static nn::Sequential make_layer(int in_ch, int out_ch, int stride) {
  nn::Sequential s;
  s->push_back(BasicBlock(in_ch, out_ch, stride));
  s->push_back(BasicBlock(out_ch, out_ch, 1));
  return s;
}

// Nearest 2x upsampling through the scale-factor overload, so a trace records the factor and not
// an output size baked from the example input.
static torch::Tensor upsample2x(const torch::Tensor& x) {
  const std::vector<double> scales{2.0, 2.0};
  return torch::upsample_nearest2d(x, c10::nullopt, scales);
}

DepthNetImpl::DepthNetImpl(const DepthNetOptions& options) : options_(options) {
  options_.validate();
  const auto enc = options_.encoder_channels();
  const auto dec = options_.decoder_channels();
  stem_conv = register_module(
      "stem_conv", nn::Conv2d(nn::Conv2dOptions(3, enc[0], 7).stride(2).padding(3).bias(false)));
  stem_bn = register_module("stem_bn", nn::BatchNorm2d(enc[0]));
  layer1 = register_module("layer1", make_layer(enc[0], enc[1], 1));
  layer2 = register_module("layer2", make_layer(enc[1], enc[2], 2));
  layer3 = register_module("layer3", make_layer(enc[2], enc[3], 2));
  layer4 = register_module("layer4", make_layer(enc[3], enc[4], 2));
  upconv0_.resize(5, nullptr);
  upconv1_.resize(5, nullptr);
  for (int i = 4; i >= 0; --i) {
    const int in0 = (i == 4) ? enc[4] : dec[i + 1];
    upconv0_[i] =
        register_module("upconv0_" + std::to_string(i), conv(in0, dec[i], 3, 1, true, true));
    // Skip from encoder level i-1 (level 0 of the decoder has none: it is at full resolution).
    const int in1 = dec[i] + (i > 0 ? enc[i - 1] : 0);
    upconv1_[i] =
        register_module("upconv1_" + std::to_string(i), conv(in1, dec[i], 3, 1, true, true));
  }
  const double init_disp =
      options_.init_depth_m > 0.0
          ? depth_to_disp(options_.init_depth_m, options_.min_depth_m, options_.max_depth_m)
          : 0.5;
  const double init_logit = std::log(init_disp / (1.0 - init_disp));
  for (int s = 0; s < DepthNetOptions::kNumScales; ++s) {
    dispconv_.push_back(
        register_module("dispconv_" + std::to_string(s), conv(dec[s], 1, 3, 1, true, true)));
    torch::NoGradGuard no_grad;
    dispconv_.back()->bias.fill_(init_logit);
  }
}

std::vector<torch::Tensor> DepthNetImpl::forward(const torch::Tensor& rgb01) {
  // monodepth2 input normalisation, inside the module so exported models take raw RGB.
  auto x = (rgb01 - 0.45) / 0.225;
  std::vector<torch::Tensor> feats;  // 1/2, 1/4, 1/8, 1/16, 1/32
  x = torch::relu(stem_bn(stem_conv(x)));
  feats.push_back(x);
  x = layer1->forward(torch::max_pool2d(x, 3, 2, 1));
  feats.push_back(x);
  x = layer2->forward(x);
  feats.push_back(x);
  x = layer3->forward(x);
  feats.push_back(x);
  x = layer4->forward(x);
  feats.push_back(x);

  std::vector<torch::Tensor> disps(DepthNetOptions::kNumScales);
  x = feats[4];
  for (int i = 4; i >= 0; --i) {
    x = torch::elu(upconv0_[i](x));
    x = upsample2x(x);
    if (i > 0) x = torch::cat({x, feats[i - 1]}, 1);
    x = torch::elu(upconv1_[i](x));
    if (i < DepthNetOptions::kNumScales) disps[i] = torch::sigmoid(dispconv_[i](x));
  }
  return disps;
}

torch::Tensor DepthNetImpl::forward_depth(const torch::Tensor& rgb01) {
  return disp_to_depth(forward(rgb01)[0], options_.min_depth_m, options_.max_depth_m);
}

void export_depth_torchscript(DepthNet& net, int height, int width, const std::string& path) {
  DepthNetOptions::check_input_size(width, height, "export_depth_torchscript: height and width");
  const bool was_training = net->is_training();
  net->eval();
  const auto example = torch::rand({1, 3, height, width});
  auto jm = trace_to_torchscript(*net, "RoboDepth", example,
                                 [&net](const torch::Tensor& x) { return net->forward_depth(x); });
  jm.save(path);
  if (was_training) net->train();
}

void ema_update(torch::nn::Module& avg, const torch::nn::Module& live, double decay) {
  torch::NoGradGuard ng;
  auto q = avg.parameters();
  const auto p = live.parameters();
  auto c = avg.buffers();
  const auto b = live.buffers();
  if (q.size() != p.size() || c.size() != b.size())
    throw std::invalid_argument("ema_update: modules of different structure");
  for (size_t i = 0; i < p.size(); ++i) {
    if (!q[i].sizes().equals(p[i].sizes()))
      throw std::invalid_argument("ema_update: parameter shapes differ");
    q[i].mul_(decay).add_(p[i].detach(), 1.0 - decay);
  }
  for (size_t i = 0; i < b.size(); ++i) {
    if (!c[i].sizes().equals(b[i].sizes()))
      throw std::invalid_argument("ema_update: buffer shapes differ");
    if (b[i].is_floating_point())
      c[i].mul_(decay).add_(b[i], 1.0 - decay);
    else
      c[i].copy_(b[i]);
  }
}

}  // namespace lapfov::perception
