// libFuzzer target: the heatmap HDF5 readers (data::read_heatmap_file, data::read_heatmap,
// format "lapfov.heatmap/1") on arbitrary file bytes (heatmap_h5), or on the files libhdf5 writes
// of arbitrary objects (heatmap_h5_objects). What an accepted file holds must satisfy what the
// reader documents it validated.
#include <cmath>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "fuzz_input.hpp"
#include "lapfov/data/heatmap_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lapfov::fuzz::InputFile file("heatmap.h5");
  using lapfov::fuzz::require;
  const std::string& path = lapfov::fuzz::write_h5_input(file, data, size);
  try {
    const lapfov::data::HeatmapFile h = lapfov::data::read_heatmap_file(path);
    require(h.partial == h.heatmap.empty(), "a heatmap exactly when not partial");
    if (!h.heatmap.empty()) {
      require(h.heatmap.type() == CV_32FC1, "heatmap f32");
      require(h.heatmap.cols == h.image_width && h.heatmap.rows == h.image_height,
              "heatmap size = image_width x image_height");
      double lo = 0, hi = 0;
      cv::minMaxLoc(h.heatmap, &lo, &hi);
      require(lo >= 0.0 && hi <= 1.0, "heatmap in [0, 1]");
    }
    require(h.tip_histogram.empty() || h.tip_histogram.type() == CV_64FC1, "histogram f64");
  } catch (const std::invalid_argument&) {
    // data::DataError: refused as documented.
  } catch (const std::exception& e) {
    lapfov::fuzz::unexpected_exception(e);
  }
  try {
    const cv::Mat hm = lapfov::data::read_heatmap(path);
    require(hm.type() == CV_32FC1 && !hm.empty(), "read_heatmap gives a f32 map");
  } catch (const std::invalid_argument&) {
  } catch (const std::exception& e) {
    lapfov::fuzz::unexpected_exception(e);
  }
  return 0;
}
