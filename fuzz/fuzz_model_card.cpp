// libFuzzer target: perception::read_model_card on arbitrary card bytes (the JSON beside a model
// file), then card_field on what was read, as the loaders do.
#include <stdexcept>

#include "fuzz_input.hpp"
#include "lapfov/perception/model_card.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lapfov::fuzz::InputFile model("card_model.pt");
  static const lapfov::fuzz::InputFile card("card_model.json");
  static const std::uint8_t kModelBytes[] = {'p', 't'};  // read_model_card needs the file
  static const bool model_written = (model.write(kModelBytes, sizeof kModelBytes), true);
  (void)model_written;
  card.write(data, size);
  try {
    const lapfov::perception::ModelCard c = lapfov::perception::read_model_card(model.path());
    for (const char* field : {"arch/width_mult", "metrics", "kind", "training/data/0"})
      (void)lapfov::perception::card_field(c, field);
  } catch (const std::invalid_argument&) {
    // data::DataError: refused as documented.
  } catch (const std::exception& e) {
    lapfov::fuzz::unexpected_exception(e);
  }
  return 0;
}
