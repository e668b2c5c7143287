#include "lapfov/perception/preprocess.hpp"

#include <stdexcept>
#include <string>

#include <torch/torch.h>
#include <opencv2/imgproc.hpp>

namespace lapfov::perception {

cv::Mat rgb_to_float(const cv::Mat& rgb, int width, int height) {
  if (rgb.empty() || rgb.type() != CV_8UC3)
    throw std::invalid_argument("rgb_to_float: need a CV_8UC3 RGB image");
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("rgb_to_float: bad size " + std::to_string(width) + "x" +
                                std::to_string(height));
  cv::Mat resized;
  if (rgb.cols == width && rgb.rows == height)
    resized = rgb;
  else
    cv::resize(rgb, resized, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  cv::Mat f;
  resized.convertTo(f, CV_32FC3, 1.0 / 255.0);
  return f;
}

at::Tensor float_rgb_to_tensor(const cv::Mat& rgb_float) {
  if (rgb_float.empty() || rgb_float.type() != CV_32FC3)
    throw std::invalid_argument("float_rgb_to_tensor: need a CV_32FC3 RGB image");
  const cv::Mat f = rgb_float.isContinuous() ? rgb_float : rgb_float.clone();
  // The blob is only borrowed: the contiguous clone is the tensor's own copy.
  return torch::from_blob(f.data, {1, f.rows, f.cols, 3}, torch::kFloat32)
      .permute({0, 3, 1, 2})
      .clone(at::MemoryFormat::Contiguous);
}

at::Tensor rgb_to_tensor(const cv::Mat& rgb, int width, int height) {
  return float_rgb_to_tensor(rgb_to_float(rgb, width, height));
}

cv::Mat map_to_image(const at::Tensor& map, cv::Size size) {
  if (map.dim() != 2 || map.scalar_type() != torch::kFloat32)
    throw std::invalid_argument("map_to_image: need a float tensor [H,W]");
  const at::Tensor m = map.contiguous().to(torch::kCPU);
  const cv::Mat small(static_cast<int>(m.size(0)), static_cast<int>(m.size(1)), CV_32FC1,
                      m.data_ptr<float>());
  cv::Mat out;
  if (small.size() == size)
    small.copyTo(out);
  else
    cv::resize(small, out, size, 0, 0, cv::INTER_LINEAR);
  return out;
}

}  // namespace lapfov::perception
