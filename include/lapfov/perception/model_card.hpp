#pragma once
// Model cards (SPEC §3): `<model>.json` beside every exported TorchScript file, holding what a
// loader needs (input size, Dmin/Dmax for depth), where the model came from (training data and
// config), its metrics, and the sha256 of the model file, which loaders verify. Shared by the
// segmentation and depth parts; free of LibTorch so tools can read cards cheaply.
//
//   ModelCard card;
//   card.kind = "segmentation"; card.input_height = 256; card.input_width = 320;
//   card.extra_json = R"({"metrics": {"val_iou": 0.9}})";
//   write_model_card("weights/seg_phantom.pt", card);   // hashes the file, writes seg_phantom.json
//   ModelCard back = read_verified_card("weights/seg_phantom.pt");  // throws on hash mismatch
#include <string>

namespace lapfov::perception {

inline constexpr const char* kModelCardFormat = "lapfov.model_card/1";

struct ModelCard {
  std::string kind;                       ///< "segmentation" | "depth"
  std::string architecture;               ///< e.g. "unet11"
  int input_height = 0, input_width = 0;  ///< the size the model was trained at [px]
  double dmin_m = 0.0, dmax_m = 0.0;      ///< depth models only (SPEC §1), 0 otherwise
  std::string sha256;                     ///< of the model file; filled by write_model_card
  /// A JSON object with everything else (architecture options, training data and config,
  /// metrics). Its keys are merged into the card's top level; read back verbatim.
  std::string extra_json = "{}";
};

/// `weights/seg_phantom.pt` -> `weights/seg_phantom.json` (extension replaced).
std::string card_path_for(const std::string& model_path);

/// Hex SHA-256 of a file's bytes (FIPS 180-4). Throws std::runtime_error if unreadable.
std::string sha256_file(const std::string& path);
/// Hex SHA-256 of a byte string.
std::string sha256_bytes(const std::string& bytes);

/// Computes the sha256 of `model_path` and writes the card to card_path_for(model_path).
void write_model_card(const std::string& model_path, ModelCard card);

/// Reads card_path_for(model_path). Throws data::DataError (bad input: the tools exit 2) naming
/// the file if the model file or its card is missing, or the card is malformed.
ModelCard read_model_card(const std::string& model_path);

/// read_model_card() and verifies that the model file's sha256 equals the card's; throws
/// data::DataError naming both hashes otherwise.
ModelCard read_verified_card(const std::string& model_path);

/// Reads a value from the card's extra_json by a '/'-separated path ("arch/width_mult"), as
/// JSON text; returns `fallback` if absent.
std::string card_field(const ModelCard& card, const std::string& path,
                       const std::string& fallback = "");

}  // namespace lapfov::perception
