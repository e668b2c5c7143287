#pragma once
// The card a traced segmentation test model needs beside its TorchScript file, so that it loads
// through the real (hash-verified) path: kind "segmentation", its architecture and input size.
#include <string>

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

}  // namespace lapfov::perception::testing
