#include "lapfov/perception/depth_predictor.hpp"

#include <stdexcept>

#include <torch/script.h>
#include <opencv2/imgproc.hpp>

#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/preprocess.hpp"

namespace lapfov::perception {

cv::Mat scope_fov_mask(const std::vector<cv::Mat>& rgb_frames, int width, int height) {
  if (rgb_frames.empty()) throw std::invalid_argument("scope_fov_mask: no frames");
  cv::Mat max_img;
  for (const auto& rgb : rgb_frames) {
    cv::Mat g;
    cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
    max_img = max_img.empty() ? g : cv::max(max_img, g);
  }
  cv::Mat small;
  if (max_img.cols == width && max_img.rows == height)
    small = max_img;
  else
    cv::resize(max_img, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  cv::blur(small, small, cv::Size(5, 5));
  cv::Mat m = small > 10;
  cv::erode(m, m, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  return m;
}

struct DepthPredictor::Impl {
  torch::jit::Module module;
  ModelCard card;
  torch::Device device{torch::kCPU};
};

DepthPredictor::DepthPredictor(const std::string& model_path, const std::string& device,
                               GraphMode graph)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = parse_device(device);
  impl_->module = load_torchscript(model_path, impl_->device, &impl_->card);
  if (impl_->card.kind != "depth")
    throw std::runtime_error(model_path + ": model card kind is '" + impl_->card.kind +
                             "', expected 'depth'");
  if (impl_->card.input_height <= 0 || impl_->card.input_width <= 0)
    throw std::runtime_error(model_path + ": model card lacks input_height/input_width");
  if (graph == GraphMode::kOptimized)
    impl_->module = prepare_for_inference(
        impl_->module, impl_->device, {1, 3, impl_->card.input_height, impl_->card.input_width});
}

DepthPredictor::~DepthPredictor() = default;
DepthPredictor::DepthPredictor(DepthPredictor&&) noexcept = default;
DepthPredictor& DepthPredictor::operator=(DepthPredictor&&) noexcept = default;

cv::Mat DepthPredictor::predict(const cv::Mat& rgb) const {
  const int h = impl_->card.input_height, w = impl_->card.input_width;
  torch::InferenceMode guard;
  auto x = rgb_to_tensor(rgb, w, h).to(impl_->device);
  return map_to_image(impl_->module.forward({x}).toTensor()[0][0], rgb.size());
}

int DepthPredictor::input_height() const {
  return impl_->card.input_height;
}
int DepthPredictor::input_width() const {
  return impl_->card.input_width;
}
double DepthPredictor::min_depth_m() const {
  return impl_->card.dmin_m;
}
double DepthPredictor::max_depth_m() const {
  return impl_->card.dmax_m;
}

}  // namespace lapfov::perception
