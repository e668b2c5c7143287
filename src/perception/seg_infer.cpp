#include "lapfov/perception/seg_infer.hpp"

#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/preprocess.hpp"

namespace lapfov::perception {

struct SegmentationModel::Impl {
  torch::jit::Module module;
  ModelCard card;
  torch::Device device{torch::kCPU};
};

SegmentationModel SegmentationModel::load(const std::string& path, const std::string& device) {
  SegmentationModel m;
  m.impl_ = std::make_shared<Impl>();
  m.impl_->device = parse_device(device);
  m.impl_->module = load_torchscript(path, m.impl_->device, &m.impl_->card);
  if (m.impl_->card.kind != "segmentation")
    throw std::invalid_argument(path + ": model card kind is '" + m.impl_->card.kind +
                                "', expected 'segmentation'");
  if (m.impl_->card.input_height <= 0 || m.impl_->card.input_width <= 0)
    throw std::invalid_argument(path + ": model card has no input size");
  return m;
}

const ModelCard& SegmentationModel::card() const {
  return impl_->card;
}

cv::Mat SegmentationModel::predict_prob(const cv::Mat& rgb) const {
  if (rgb.empty() || rgb.type() != CV_8UC3)
    throw std::invalid_argument("SegmentationModel: need a CV_8UC3 RGB image");
  torch::InferenceMode guard;
  torch::Tensor x =
      rgb_to_tensor(rgb, impl_->card.input_width, impl_->card.input_height).to(impl_->device);
  torch::Tensor logits = impl_->module.forward({x}).toTensor();
  logits =
      torch::nn::functional::interpolate(logits, torch::nn::functional::InterpolateFuncOptions()
                                                     .size(std::vector<int64_t>{rgb.rows, rgb.cols})
                                                     .mode(torch::kBilinear)
                                                     .align_corners(false));
  torch::Tensor p = torch::softmax(logits, 1).select(1, 1)[0].contiguous().to(torch::kCPU);
  cv::Mat out(rgb.rows, rgb.cols, CV_32FC1);
  std::memcpy(out.data, p.data_ptr<float>(), sizeof(float) * rgb.rows * rgb.cols);
  return out;
}

cv::Mat SegmentationModel::predict_mask(const cv::Mat& rgb) const {
  // argmax over two classes == probability of class 1 above 0.5.
  cv::Mat m = predict_prob(rgb) > 0.5f;
  m.convertTo(m, CV_8U, 1.0 / 255.0);
  return m;
}

void set_inference_threads(int n) {
  if (n < 0) throw std::invalid_argument("--threads must be >= 0 (0 = LibTorch default)");
  if (n > 0) torch::set_num_threads(n);
}

}  // namespace lapfov::perception
