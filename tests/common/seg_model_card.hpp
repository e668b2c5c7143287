#pragma once
// The card a traced segmentation test model needs beside its TorchScript file, so that it loads
// through the real (hash-verified) path: kind "segmentation", its architecture and input size;
// and the reference the serving path is compared with: logits resized to the image.
#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "lapfov/perception/model_card.hpp"

namespace lapfov::perception::testing {

/// Writes `model_path`'s card (write_model_card hashes the already saved model file).
inline void write_segmentation_card(const std::string& model_path, const std::string& architecture,
                                    int input_height, int input_width) {
  ModelCard card;
  card.kind = "segmentation";
  card.architecture = architecture;
  card.input_height = input_height;
  card.input_width = input_width;
  write_model_card(model_path, card);
}

/// [B, C, h, w] logits resized bilinearly to rows x cols (align_corners false): what a mask or
/// probability at the image's size is computed from.
inline torch::Tensor resize_logits(const torch::Tensor& logits, int rows, int cols) {
  return torch::nn::functional::interpolate(logits, torch::nn::functional::InterpolateFuncOptions()
                                                        .size(std::vector<int64_t>{rows, cols})
                                                        .mode(torch::kBilinear)
                                                        .align_corners(false));
}

}  // namespace lapfov::perception::testing
