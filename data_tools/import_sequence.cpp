// import_sequence: a lab's own recording -> HDF5 sequence (docs/formats.md).
//   import_sequence --images DIR | --video FILE --poses poses.csv --calib calib.yaml --out seq.h5
//                   [--tool-seg-model weights/seg_tool.pt]   (writes /tool_mask, LibTorch builds)
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/data/sequence.hpp"
#ifdef LAPFOV_IMPORT_WITH_SEG
#include "lapfov/perception/seg_infer.hpp"
#endif

using namespace lapfov;
namespace fs = std::filesystem;

namespace {

constexpr char kAbout[] =
    R"(import_sequence: images or video + pose log + calibration -> HDF5 sequence (lapfov.sequence/1))";

struct Options {
  std::string images, video, poses, calib, out, name = "seq000", tool_seg_model;
  double dt_s = 1.0 / 30.0;
};

// `<out>.partial-<pid>`, removed on destruction unless commit() renamed it to `out`.
struct PartialFile {
  explicit PartialFile(const std::string& out)
      : out(out), path(out + ".partial-" + std::to_string(::getpid())) {}
  ~PartialFile() {
    std::error_code ec;
    if (!committed) fs::remove(path, ec);
  }
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;
  void commit() {
    fs::rename(path, out);  // throws filesystem_error (exit 1) if it cannot
    committed = true;
  }
  std::string out, path;
  bool committed = false;
};

int run(const Options& o) {
  if (o.images.empty() == o.video.empty())
    throw std::invalid_argument("give exactly one of --images or --video");
  app::require_parent_folder("--out", o.out);
  const auto poses = data::read_pose_csv(o.poses, o.dt_s);
  const auto calib = data::read_calibration_yaml(o.calib);
#ifdef LAPFOV_IMPORT_WITH_SEG
  std::unique_ptr<perception::SegmentationModel> tool_seg;
  if (!o.tool_seg_model.empty())
    tool_seg = std::make_unique<perception::SegmentationModel>(
        perception::SegmentationModel::load(o.tool_seg_model));
#else
  if (!o.tool_seg_model.empty())
    throw std::invalid_argument("--tool-seg-model needs a build with LibTorch (LAPFOV_WITH_TORCH)");
#endif
  // A video is decoded once to count its frames: container counts are not reliable.
  const std::unique_ptr<data::FrameSource> src =
      o.images.empty() ? data::open_video(o.video, true) : data::open_image_folder(o.images);
  const std::string source = src->describe();
  if (static_cast<long>(poses.size()) != src->frame_count())
    throw data::DataError(o.poses + ": frame-count mismatch: " + std::to_string(poses.size()) +
                          " poses for " + std::to_string(src->frame_count()) + " frames in " +
                          source);
  const cv::Size size = src->frame_size();
  if (calib.image_width > 0 &&
      (calib.image_width != size.width || calib.image_height != size.height))
    throw data::DataError(o.calib + ": image_size " + std::to_string(calib.image_width) + "x" +
                          std::to_string(calib.image_height) + " does not match the frames (" +
                          std::to_string(size.width) + "x" + std::to_string(size.height) + " in " +
                          source + ")");
  data::SequenceMeta meta;
  meta.name = o.name;
  meta.num_frames = static_cast<int>(src->frame_count());
  meta.height = size.height;
  meta.width = size.width;
  meta.K = calib.K;
  meta.dist = calib.dist;
  meta.T_ee_cam = calib.T_ee_cam;
  meta.has_tool_mask = !o.tool_seg_model.empty();
  // Written under a temporary name and renamed when complete: a failed import leaves no file.
  PartialFile partial(o.out);
  data::SequenceWriter w(partial.path);
  w.begin_sequence(meta);
  core::Progress prog(meta.num_frames, "import_sequence", "frames", std::cerr, 2.0);
  data::SourceFrame sf;
  for (int i = 0; i < meta.num_frames; ++i) {
    // Sizes are checked by the source: every frame has the first one's.
    if (!src->grab({}, sf))
      throw data::DataError(source + ": frame " + std::to_string(i) + ": decode failed");
    data::Frame f;
    f.image = sf.rgb;
#ifdef LAPFOV_IMPORT_WITH_SEG
    if (tool_seg) f.tool_mask = tool_seg->predict_mask(f.image) * 255;  // 0/255 like synth_phantom
#endif
    f.T_base_ee = poses[i].T_base_ee;
    f.timestamp_s = poses[i].t_s;
    w.append(f);
    prog.advance();
  }
  w.end_sequence();
  w.close();
  partial.commit();
  prog.finish();
  std::cerr << "[import_sequence] wrote " << o.out << " /sequences/" << o.name << ": "
            << meta.num_frames << " frames " << meta.width << "x" << meta.height << "\n";
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  app.add_option("--images", o.images, "folder of frames (png/jpg), sorted by name");
  app.add_option("--video", o.video, "video file (any format OpenCV/FFmpeg decodes)");
  app.add_option("--poses", o.poses,
                 "pose CSV (T_base_ee), one row per frame; header t,x,y,z,qx,qy,qz,qw (any "
                 "order) or [t,]T_base_ee_00..T_base_ee_33; without a header 8 values in that "
                 "order, or 16 (17 with t) row-major; seconds, metres (docs/formats.md)")
      ->required();
  app.add_option(
         "--calib", o.calib,
         "YAML with K (3x3), optional dist (OpenCV order), optional image_size [w, h] (must "
         "match the frames), T_ee_cam (4x4, metres) (docs/formats.md)")
      ->required();
  app.add_option("--out", o.out, "output HDF5 file")->required();
  app.add_option("--name", o.name, "sequence name inside the file");
  app.add_option("--tool-seg-model", o.tool_seg_model,
                 "instrument segmenter (e.g. weights/seg_tool_phantom.pt, or one trained on your "
                 "frames): writes its masks as /tool_mask, which train_robodepth --tool-weight "
                 "needs")
      ->check(CLI::ExistingFile);
  app.add_option("--dt", o.dt_s, "frame period for 16-value pose rows without time [s]");
  app::mark_paths(app, app::PathRole::kRead,
                  {"--images", "--video", "--poses", "--calib", "--tool-seg-model"});
  app::mark_paths(app, app::PathRole::kWrite, {"--out"});
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"import_sequence", kAbout}, add_options, run);
}
