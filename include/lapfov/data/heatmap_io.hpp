#pragma once
// Heatmap files, HDF5 (SPEC §3, format "lapfov.heatmap/1"):
//
//   /                      attr format = "lapfov.heatmap/1", partial (0/1), image_width,
//                          image_height, frames_used, frames_total, detections, bridged,
//                          rejected, missed, bandwidth_u, bandwidth_v, sources (one per line)
//   /heatmap               f32 [H,W]  KDE of the tip positions, max 1 (absent in a partial file)
//   /tip_histogram         f64 [B,B]  counts over normalised coordinates (row v, column u): the
//                                     sufficient statistic that partial results merge by
//   /tip_points            f64 [N,4]  u, v, frame index, source (1 segmenter, 2 tracker); optional
//   /representative_frame  u8  [h,w,3] RGB frame the PNG is drawn over; optional
//
//   lapfov::data::HeatmapFile f = lapfov::data::read_heatmap_file("heatmap.h5");
//   cv::Mat dm = lapfov::data::read_heatmap("heatmap.h5");   // just /heatmap, validated
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/data/errors.hpp"

namespace lapfov::data {

inline constexpr const char* kHeatmapFormat = "lapfov.heatmap/1";

struct HeatmapStats {
  long frames_total = 0;  ///< frames decoded
  long frames_used = 0;   ///< frames with a tip position (segmenter or tracker)
  long detections = 0;    ///< accepted segmenter tips
  long bridged = 0;       ///< positions from the tracker
  long rejected = 0;      ///< segmenter tips rejected as implausible
  long missed = 0;        ///< frames with no position
};

struct HeatmapFile {
  cv::Mat heatmap;             ///< CV_32FC1 [H,W], max 1; empty in a partial file
  cv::Mat tip_histogram;       ///< CV_64FC1 [B,B]
  cv::Mat tip_points;          ///< CV_64FC1 [N,4]; may be empty
  cv::Mat representative_rgb;  ///< CV_8UC3; may be empty
  std::vector<std::string> sources;
  int image_width = 0, image_height = 0;  ///< size the heatmap was rendered at [px]
  HeatmapStats stats;
  double bandwidth_u = 0.0, bandwidth_v = 0.0;  ///< KDE bandwidths, normalised units
  bool partial = false;
};

/// Creates (truncates) `path`. Throws DataError when the contents are inconsistent (a non-partial
/// file without a heatmap, NaN, wrong types) or the file cannot be written.
void write_heatmap_file(const std::string& path, const HeatmapFile& f);

/// Reads and validates: format attribute, dtypes and shapes, /heatmap size equal to the
/// image_width/image_height attributes, finite values, heatmap max 1 and >= 0, histogram counts
/// non-negative. Throws DataError naming file and field.
HeatmapFile read_heatmap_file(const std::string& path);

/// Only /heatmap (validated as above) for a consumer such as deploy. Throws DataError for a
/// partial file.
cv::Mat read_heatmap(const std::string& path);

}  // namespace lapfov::data
