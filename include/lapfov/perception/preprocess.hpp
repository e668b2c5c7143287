#pragma once
// The input of both networks, one conversion for training, validation and inference: an RGB image
// (CV_8UC3, channels in R, G, B order, 0..255) resized with area interpolation to the network
// size and divided by 255, as a float tensor [1,3,H,W] in [0,1]. Normalisation, where a network
// has one, happens inside the exported model.
//
//   torch::Tensor x = lapfov::perception::rgb_to_tensor(rgb, card.input_width, card.input_height);
//
// rgb_to_float is the same conversion for code that keeps working on images (the segmentation
// augmentation), float_rgb_to_tensor the layout change after it. The header forward-declares
// at::Tensor (torch::Tensor), so torch-free code can include it for rgb_to_float.
#include <ATen/core/ATen_fwd.h>
#include <opencv2/core.hpp>

namespace lapfov::perception {

/// CV_8UC3 RGB -> CV_32FC3 RGB in [0,1] at width x height (area interpolation; the pixels are
/// only scaled when the size already matches). Throws std::invalid_argument for another type or
/// a non-positive size.
cv::Mat rgb_to_float(const cv::Mat& rgb, int width, int height);

/// CV_32FC3 RGB (as from rgb_to_float or the augmentation) -> a new float tensor [1,3,H,W].
at::Tensor float_rgb_to_tensor(const cv::Mat& rgb_float);

/// float_rgb_to_tensor(rgb_to_float(rgb, width, height)): the network input, on the CPU.
at::Tensor rgb_to_tensor(const cv::Mat& rgb, int width, int height);

/// The way back for a per-pixel output: a float tensor [H,W] (any device) -> CV_32FC1 at `size`,
/// copied at the network's own size, else resized bilinearly (half-pixel centres, as
/// interpolate(align_corners = false)).
cv::Mat map_to_image(const at::Tensor& map, cv::Size size);

}  // namespace lapfov::perception
