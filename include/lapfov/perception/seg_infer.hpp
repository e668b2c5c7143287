#pragma once
// Inference with an exported segmenter (TorchScript + card), LibTorch hidden behind a pimpl so
// tools like eval_seg, build_heatmap and deploy need no torch headers.
//
//   auto seg = lapfov::perception::SegmentationModel::load("weights/seg_phantom.pt");
//   cv::Mat mask = seg.predict_mask(rgb);            // CV_8UC1 {0,1}, same size as rgb
//   auto tip = lapfov::perception::tip_point(mask);
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "lapfov/perception/inference.hpp"
#include "lapfov/perception/model_card.hpp"

namespace lapfov::perception {

class SegmentationModel {
 public:
  /// Verifies the sha256 against `<model>.json` and loads. `device`: "cpu" or "cuda[:N]";
  /// `graph`: optimized for inference (the default) or as exported (inference.hpp).
  static SegmentationModel load(const std::string& path, const std::string& device = "cpu",
                                GraphMode graph = GraphMode::kOptimized);

  const ModelCard& card() const;
  /// `rgb`: CV_8UC3 RGB of any size. The image is resized to the card's input size, the logits
  /// are resized back bilinearly, and a pixel is tip where class 1 is the argmax, the rule the
  /// trainer validates with (two classes: the sign of l1 - l0, i.e. probability above one half).
  /// Returns CV_8UC1 {0,1} at the image's size.
  cv::Mat predict_mask(const cv::Mat& rgb) const;
  /// Tip probability (softmax class 1), CV_32FC1 at the image's size.
  cv::Mat predict_prob(const cv::Mat& rgb) const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace lapfov::perception
