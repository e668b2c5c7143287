// import_segmentation: instrument annotations (EndoVis 2017/2018, CholecSeg8k, LabelMe, CVAT,
// COCO) -> segmentation folder (SPEC §3: images/<id>.png + masks/<id>.png, 255 = instrument).
//   import_segmentation --format cholecseg8k --input CholecSeg8k/video01 --out data/cholec01
//   import_segmentation --format coco --input instances.json --images imgs/ --out data/lab_set
//                       --labels grasper,hook
#include <iomanip>
#include <iostream>
#include <sstream>

#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/data/segmentation_import.hpp"

using namespace lapfov;

namespace {

constexpr char kAbout[] =
    R"(import_segmentation: instrument annotations -> segmentation folder (images/<id>.png + masks/<id>.png, 0 = background, 255 = instrument))";

struct Options {
  std::string format, input, images, out;
  std::vector<std::string> labels;
  bool list_labels = false;
};

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

int run(const Options& o) {
  data::ImportOptions io;
  io.format = data::parse_annotation_format(o.format);
  io.input = o.input;
  io.images = o.images;
  io.labels = o.labels;
  if (o.list_labels) io.labels.clear();  // list them even when a requested one is unknown
  const data::SegmentationImporter imp(io);
  if (o.list_labels) {
    std::cout << "classes of " << o.input << " (" << o.format
              << "): " << join(imp.available_labels())
              << "\ndefault instrument classes: " << join(imp.labels()) << "\n";
    return 0;
  }
  if (o.out.empty()) throw std::invalid_argument("--out is required");
  data::SegmentationFolderWriter writer(o.out);
  core::Progress prog(static_cast<std::int64_t>(imp.size()), "import_segmentation", "images",
                      std::cerr, 2.0);
  size_t with_instrument = 0, unmatched = 0;
  double fg_pixels = 0, pixels = 0;
  for (size_t i = 0; i < imp.size(); ++i) {
    size_t u = 0;
    const data::SegmentationSample s = imp.load(i, &u);
    const int n = cv::countNonZero(s.mask);
    with_instrument += n > 0;
    fg_pixels += n;
    pixels += static_cast<double>(s.mask.total());
    unmatched += u;
    writer.write(s);
    prog.advance();
  }
  writer.finish();
  std::ostringstream line;
  line << "[import_segmentation] wrote " << o.out << ": " << imp.size() << " images ("
       << with_instrument << " with instrument), instrument " << std::fixed << std::setprecision(2)
       << 100.0 * fg_pixels / pixels << " % of pixels; classes: " << join(imp.labels());
  if (imp.instrument_shapes() > 0) line << "; " << imp.instrument_shapes() << " shapes";
  if (imp.skipped_shapes() > 0) line << ", " << imp.skipped_shapes() << " of another kind skipped";
  if (unmatched > 0) line << "; " << unmatched << " mask pixels of no class (background)";
  std::cerr << line.str() << "\n";
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  app.add_option("--format", o.format,
                 "endovis17 | endovis18 | cholecseg8k | labelme | cvat | coco (layouts in "
                 "docs/formats.md)")
      ->required();
  app.add_option("--input", o.input,
                 "dataset folder (endovis17/18, cholecseg8k, labelme) or annotation file (cvat "
                 "XML, coco JSON)")
      ->required();
  app.add_option("--images", o.images,
                 "image folder of a cvat/coco file (empty: the annotation file's folder)");
  app.add_option("--out", o.out, "output segmentation folder (new or empty)");
  app.add_option("--labels", o.labels,
                 "classes that count as instrument, comma-separated, case-insensitive (empty: the "
                 "format's default, see --list-labels)")
      ->delimiter(',');
  app.add_flag("--list-labels", o.list_labels,
               "print the input's classes and the default instrument classes, write nothing");
  app::mark_paths(app, app::PathRole::kRead, {"--input", "--images"});
  app::mark_paths(app, app::PathRole::kWrite, {"--out"});
}

}  // namespace

int main(int argc, char** argv) {
  return app::tool_main<Options>(argc, argv, {"import_segmentation", kAbout}, add_options, run);
}
