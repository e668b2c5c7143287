#pragma once
// Instrument annotations in the formats labs have -> binary instrument masks at each image's size,
// for the segmentation folder of SPEC §3 (written with SegmentationFolderWriter).
//
//   lapfov::data::ImportOptions o;
//   o.format = lapfov::data::AnnotationFormat::kCoco;
//   o.input = "instances.json";  o.images = "images/";  o.labels = {"grasper"};
//   lapfov::data::SegmentationImporter imp(o);       // reads the layout / annotation file
//   for (size_t i = 0; i < imp.size(); ++i) {
//     lapfov::data::SegmentationSample s = imp.load(i);   // RGB image, mask 0/1
//   }
//
// Formats (`input` is a folder unless said otherwise):
// - endovis17: `instrument_dataset_N/left_frames/<f>.png` + `ground_truth/<Name>_labels/<f>.png`
//   (one folder per instrument; any non-zero pixel, whatever its part value, is that instrument).
//   `input` is the dataset root or one instrument_dataset_N. Labels: the <Name>s; default all
//   but `Other*` (not an instrument, as in the challenge's binary task).
// - endovis18: `seq_N/left_frames/<f>.png` + `seq_N/labels/<f>.png` colour-coded, with the
//   classes in `labels.json` (`[{"name", "color": [r,g,b], "classid"}]`, in seq_N/ or the root).
//   Default: instrument-shaft, -clasper, -wrist, suction-instrument, ultrasound-probe.
// - cholecseg8k: `videoNN/videoNN_XXXXX/frame_K_endo.png` + `frame_K_endo_watershed_mask.png`
//   (class = grey value 50, 11, 21, 13, 12, 31, 23, 24, 25, 32, 22, 33, 5 for classes 0..12), or
//   failing that `frame_K_endo_color_mask.png` (the class colours). Default: Grasper,
//   L-hook Electrocautery. Pixels of no class's value count as background (`unmatched_pixels`).
//   Ids are `videoNN_XXXXX_frame_00000K` (zero-padded: name order is time order).
// - labelme: a folder of LabelMe `*.json` (shapes `polygon`, `rectangle`); the image is
//   `imagePath` next to the JSON, or the embedded `imageData`. Default: every label.
// - cvat: a CVAT "for images 1.1" XML file (`<image name width height>` with `<polygon label
//   points="x,y;...">`; other shapes are counted, not drawn); images under `images`. Default: all.
// - coco: a COCO instances JSON (`segmentation` as polygons, uncompressed RLE `{"counts": [..],
//   "size": [h, w]}` or compressed RLE strings); images under `images`. Default: every category.
//   Images without annotations have empty masks.
// Label names compare case-insensitively; a name that is not a class of the input is refused with
// the list of the available ones. Polygon pixels: COCO and CVAT place a pixel's centre at
// (x+0.5, y+0.5) and fill pixels whose centre is inside (COCO's pixel grid; pycocotools' own
// rasteriser can differ on boundary pixels); LabelMe places it at (x, y) and includes the outline
// (what LabelMe's own export draws). Every failure is a
// DataError naming the file (and the image, shape or field).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/data/segmentation_folder.hpp"

namespace lapfov::data {

enum class AnnotationFormat { kEndoVis17, kEndoVis18, kCholecSeg8k, kLabelMe, kCvat, kCoco };
inline constexpr const char* kAnnotationFormatNames[] = {"endovis17", "endovis18", "cholecseg8k",
                                                         "labelme",   "cvat",      "coco"};
AnnotationFormat parse_annotation_format(const std::string& s);
const char* to_string(AnnotationFormat f) noexcept;

struct ImportOptions {
  AnnotationFormat format = AnnotationFormat::kCoco;
  std::string input;                ///< folder, or the annotation file (cvat, coco)
  std::string images;               ///< image folder for cvat/coco; empty = the file's folder
  std::vector<std::string> labels;  ///< classes that count as instrument; empty = the default
};

class SegmentationImporter {
 public:
  /// Reads the layout or the annotation file and resolves the labels; throws DataError.
  explicit SegmentationImporter(const ImportOptions& options);
  ~SegmentationImporter();
  SegmentationImporter(SegmentationImporter&&) noexcept;
  SegmentationImporter& operator=(SegmentationImporter&&) noexcept;

  size_t size() const;
  /// Output id of sample i (unique; file stem, prefixed by its sequence where the layout has
  /// several).
  const std::string& id(size_t i) const;
  /// Decodes image i (CV_8UC3 RGB) and builds its mask (CV_8UC1 {0,1}, the image's size).
  /// `unmatched_pixels`, if given, receives the label-map pixels whose value is no class
  /// (CholecSeg8k, EndoVis18; counted as background).
  SegmentationSample load(size_t i, size_t* unmatched_pixels = nullptr) const;
  /// Classes counted as instrument, and every class the input declares.
  const std::vector<std::string>& labels() const;
  const std::vector<std::string>& available_labels() const;
  /// Annotated shapes of the chosen labels (polygons, RLEs, rectangles; 0 for label-map
  /// formats), and shapes of a kind that is not drawn (CVAT boxes or points, LabelMe lines ...).
  size_t instrument_shapes() const;
  size_t skipped_shapes() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// ----------------------------------------------------------------------- building blocks
/// Where a polygon's coordinates put a pixel: kCornerOrigin = pixel (x, y) spans
/// [x, x+1) x [y, y+1) (COCO, CVAT); kCentreOrigin = pixel (x, y) is centred on (x, y) and the
/// outline belongs to the polygon (LabelMe / PIL ImageDraw).
enum class PixelConvention { kCornerOrigin, kCentreOrigin };

/// Sets to 1 the pixels of `mask` (CV_8UC1) inside the polygon (even-odd rule). Throws DataError
/// "WHAT: polygon vertex (x, y) outside the WxH image" for a vertex outside [0, W] x [0, H]
/// (kCornerOrigin) or [-0.5, W-0.5] x [-0.5, H-0.5] (kCentreOrigin), and for fewer than 3 vertices.
void fill_polygon(cv::Mat& mask, const std::vector<cv::Point2d>& polygon, PixelConvention conv,
                  const std::string& what);

/// COCO run-length encoding: runs alternate 0s and 1s, starting with 0s, over the mask in
/// column-major order (pycocotools' rleToString / rleFrString for the string form).
std::vector<std::uint32_t> coco_rle_decode_string(const std::string& counts,
                                                  const std::string& what);
std::string coco_rle_encode_string(const std::vector<std::uint32_t>& counts);
/// Mask (CV_8UC1 {0,1}, h x w) of the runs; throws DataError when they don't sum to h*w.
cv::Mat coco_rle_to_mask(const std::vector<std::uint32_t>& counts, int height, int width,
                         const std::string& what);
std::vector<std::uint32_t> coco_rle_from_mask(const cv::Mat& mask01);

}  // namespace lapfov::data
