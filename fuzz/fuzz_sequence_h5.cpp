// libFuzzer target: data::SequenceFile (format "lapfov.sequence/1") on arbitrary file bytes
// (sequence_h5), or on the files libhdf5 writes of arbitrary objects (sequence_h5_objects).
// Opening validates every sequence; each accepted one has its first and last frames read with
// every field, and what comes back must match the validated metadata.
#include <stdexcept>

#include "fuzz_input.hpp"
#include "lapfov/data/sequence.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lapfov::fuzz::InputFile file("sequence.h5");
  using lapfov::fuzz::require;
  try {
    const lapfov::data::SequenceFile f(lapfov::fuzz::write_h5_input(file, data, size));
    for (const std::string& name : f.names()) {
      const lapfov::data::SequenceMeta& m = f.meta(name);
      require(m.num_frames > 0 && m.height > 0 && m.width > 0, "validated sizes are positive");
      require(f.poses(name).size() == static_cast<std::size_t>(m.num_frames), "one pose a frame");
      require(f.timestamps(name).size() == static_cast<std::size_t>(m.num_frames),
              "one timestamp a frame");
      for (const int i : {0, m.num_frames - 1}) {
        const lapfov::data::Frame fr = f.read_frame(name, i);
        require(fr.image.rows == m.height && fr.image.cols == m.width, "image size = meta");
        require(fr.depth.empty() != m.has_depth, "depth present as the meta says");
        require(fr.tip_mask.empty() != m.has_tip_mask, "tip mask present as the meta says");
        require(fr.tool_mask.empty() != m.has_tool_mask, "tool mask present as the meta says");
      }
    }
  } catch (const std::invalid_argument&) {
    // data::DataError: refused as documented.
  } catch (const std::exception& e) {
    lapfov::fuzz::unexpected_exception(e);
  }
  return 0;
}
