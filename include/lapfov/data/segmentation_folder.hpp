#pragma once
// EndoVis-style segmentation folders (SPEC §3): DIR/images/<id>.png + DIR/masks/<id>.png,
// mask 0 = background, >0 = instrument tip.
//
//   lapfov::data::SegmentationFolder set("phantom/set1");   // lists and pairs files, throws
//   for (size_t i = 0; i < set.size(); ++i) {
//     lapfov::data::SegmentationSample s = set.load(i);   // image CV_8UC3 RGB, mask 0/1
//   }
//
// Opening checks the layout only (folders exist, not empty, every image has a mask); load()
// checks the content (decodable PNG, equal sizes, binary mask) and throws DataError naming the
// file. load_all() loads and checks every sample, so a bad file fails before training starts.
// SegmentationFolderWriter writes the layout (import_segmentation).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/data/errors.hpp"

namespace lapfov::data {

struct SegmentationSample {
  std::string id;  ///< file stem shared by image and mask
  cv::Mat image;   ///< CV_8UC3, RGB order
  cv::Mat mask;    ///< CV_8UC1, values {0, 1}; 1 = instrument tip
};

class SegmentationFolder {
 public:
  /// Throws DataError if `dir/images` or `dir/masks` is missing, holds no image, or an image has
  /// no mask of the same stem.
  explicit SegmentationFolder(const std::string& dir);

  size_t size() const { return ids_.size(); }
  const std::vector<std::string>& ids() const { return ids_; }
  const std::string& dir() const { return dir_; }
  std::string image_path(size_t i) const;
  std::string mask_path(size_t i) const;

  /// Reads sample i. Throws DataError for an undecodable file, an image/mask size mismatch, or a
  /// mask that is not binary (more than one non-zero value, or colour channels that differ).
  SegmentationSample load(size_t i) const;
  std::vector<SegmentationSample> load_all() const;

 private:
  std::string dir_;
  std::vector<std::string> ids_;
};

/// Writes a segmentation folder: `dir/images/<id>.png` (the RGB image) and `dir/masks/<id>.png`
/// (0 / 255). Refuses a folder whose images/ already holds a PNG, an id written twice, a mask of
/// another size than its image or with values other than 0/1. The files written are removed again
/// unless finish() is called, so a run that fails half-way leaves no half folder behind.
///
///   SegmentationFolderWriter w("data/real_set");
///   w.write(sample);   // ... for every sample
///   w.finish();
class SegmentationFolderWriter {
 public:
  explicit SegmentationFolderWriter(const std::string& dir);
  ~SegmentationFolderWriter();
  SegmentationFolderWriter(const SegmentationFolderWriter&) = delete;
  SegmentationFolderWriter& operator=(const SegmentationFolderWriter&) = delete;

  void write(const SegmentationSample& s);
  size_t count() const { return written_.size(); }
  void finish() { finished_ = true; }

 private:
  std::string dir_;
  std::vector<std::string> written_;  ///< ids, in order
  bool finished_ = false;
};

/// Converts a decoded mask (8/16-bit, 1/3/4 channels) to CV_8UC1 {0,1}; `what` names the file in
/// errors. Exposed for tests and for tools that read single masks.
cv::Mat binarize_mask(const cv::Mat& raw, const std::string& what);

}  // namespace lapfov::data
