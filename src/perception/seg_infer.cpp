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

SegmentationModel SegmentationModel::load(const std::string& path, const std::string& device,
                                          GraphMode graph) {
  SegmentationModel m;
  m.impl_ = std::make_shared<Impl>();
  m.impl_->device = parse_device(device);
  m.impl_->module = load_torchscript(path, m.impl_->device, &m.impl_->card);
  if (m.impl_->card.kind != "segmentation")
    throw std::invalid_argument(path + ": model card kind is '" + m.impl_->card.kind +
                                "', expected 'segmentation'");
  if (m.impl_->card.input_height <= 0 || m.impl_->card.input_width <= 0)
    throw std::invalid_argument(path + ": model card has no input size");
  if (graph == GraphMode::kOptimized)
    m.impl_->module =
        prepare_for_inference(m.impl_->module, m.impl_->device,
                              {1, 3, m.impl_->card.input_height, m.impl_->card.input_width});
  return m;
}

const ModelCard& SegmentationModel::card() const {
  return impl_->card;
}

namespace {

// Tip score at the image's size. Two classes: the logit of class 1 over class 0, l1 - l0, resized
// bilinearly (the resize is linear: the difference of the resized logits). More classes (then
// `*prob` is set), over the logits resized to the image: the softmax probability of class 1, or
// with `argmax` 1 where class 1 is the most likely and 0 elsewhere. CV_32FC1.
cv::Mat tip_score(torch::jit::Module& module, const ModelCard& card, const torch::Device& device,
                  const cv::Mat& rgb, bool argmax, bool* prob) {
  if (rgb.empty() || rgb.type() != CV_8UC3)
    throw std::invalid_argument("SegmentationModel: need a CV_8UC3 RGB image");
  torch::InferenceMode guard;
  const int h = card.input_height, w = card.input_width;
  const bool same_size = rgb.rows == h && rgb.cols == w;
  torch::Tensor x = rgb_to_tensor(rgb, w, h).to(device);
  torch::Tensor logits = module.forward({x}).toTensor();
  *prob = logits.size(1) != 2;
  if (*prob) {
    if (!same_size)
      logits = torch::nn::functional::interpolate(
          logits, torch::nn::functional::InterpolateFuncOptions()
                      .size(std::vector<int64_t>{rgb.rows, rgb.cols})
                      .mode(torch::kBilinear)
                      .align_corners(false));
    const torch::Tensor p = (argmax ? (logits.argmax(1) == 1).to(torch::kFloat)
                                    : torch::softmax(logits, 1).select(1, 1))[0]
                                .contiguous()
                                .to(torch::kCPU);
    return cv::Mat(rgb.rows, rgb.cols, CV_32FC1, p.data_ptr<float>()).clone();
  }
  return map_to_image((logits.select(1, 1) - logits.select(1, 0))[0], rgb.size());
}

}  // namespace

cv::Mat SegmentationModel::predict_prob(const cv::Mat& rgb) const {
  bool prob = false;
  cv::Mat s = tip_score(impl_->module, impl_->card, impl_->device, rgb, false, &prob);
  if (prob) return s;
  // softmax over two classes: 1 / (1 + exp(l0 - l1))
  cv::exp(-s, s);
  s += 1.0;
  cv::divide(1.0, s, s);
  return s;
}

cv::Mat SegmentationModel::predict_mask(const cv::Mat& rgb) const {
  // Where class 1 is the argmax: over two classes l1 - l0 > 0 (== probability above 0.5).
  bool prob = false;
  const cv::Mat s = tip_score(impl_->module, impl_->card, impl_->device, rgb, true, &prob);
  cv::Mat m = prob ? s > 0.5f : s > 0.0f;
  m.convertTo(m, CV_8U, 1.0 / 255.0);
  return m;
}

}  // namespace lapfov::perception
