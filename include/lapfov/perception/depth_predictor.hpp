#pragma once
// Inference with an exported RoboDepth model (TorchScript + verified model card): any RGB image
// in, metric depth at the image's own size out. No LibTorch in this header.
//
//   lapfov::perception::DepthPredictor depth("weights/robodepth_phantom.pt");
//   cv::Mat depth_m = depth.predict(rgb);                 // CV_32F [m], rgb CV_8UC3 RGB
//   double tip_m = lapfov::perception::median_in_mask(depth_m, tip_mask);
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/perception/inference.hpp"

namespace lapfov::perception {

class DepthPredictor {
 public:
  /// Loads `model_path` after checking its sha256 against `<model>.json`; the card's
  /// input_height/width set the resolution the network runs at; `graph`: optimized for inference
  /// (the default) or as exported (inference.hpp). Throws std::runtime_error.
  explicit DepthPredictor(const std::string& model_path, const std::string& device = "cpu",
                          GraphMode graph = GraphMode::kOptimized);
  ~DepthPredictor();
  DepthPredictor(DepthPredictor&&) noexcept;
  DepthPredictor& operator=(DepthPredictor&&) noexcept;

  /// rgb: CV_8UC3 in RGB order, any size. Resized (area) to the model's input size, run, and the
  /// depth upsampled (bilinear) back to rgb's size. Returns CV_32FC1 depth [m].
  cv::Mat predict(const cv::Mat& rgb) const;

  int input_height() const;
  int input_width() const;
  double min_depth_m() const;
  double max_depth_m() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The scope's image circle (field stop) at (width, height): pixels dark in every given frame are
/// outside it (tissue is lit wherever the optics see; frames spread over a sequence keep the dark
/// shaft from looking like border). Box-filtered before the threshold against sensor noise, then
/// eroded by 1 px for the rim. CV_8UC1, 255 inside.
cv::Mat scope_fov_mask(const std::vector<cv::Mat>& rgb_frames, int width, int height);

}  // namespace lapfov::perception
