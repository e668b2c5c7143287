// libFuzzer target: data::read_calibration_yaml on arbitrary file bytes, with and without the
// hand-eye transform required. An accepted file gives finite K and T_ee_cam.
#include <stdexcept>

#include "fuzz_input.hpp"
#include "lapfov/data/pose_import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lapfov::fuzz::InputFile file("calibration.yaml");
  using lapfov::fuzz::require;
  const std::string& path = file.write(data, size);
  for (const bool require_T_ee_cam : {true, false}) {
    try {
      const lapfov::data::Calibration c =
          lapfov::data::read_calibration_yaml(path, require_T_ee_cam);
      require(c.K.allFinite() && c.T_ee_cam.allFinite(), "finite K and T_ee_cam");
      require(!require_T_ee_cam || c.has_T_ee_cam, "T_ee_cam present when required");
    } catch (const std::invalid_argument&) {
      // data::DataError: refused as documented.
    } catch (const std::exception& e) {
      lapfov::fuzz::unexpected_exception(e);
    }
  }
  return 0;
}
