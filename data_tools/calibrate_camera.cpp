// calibrate_camera: chessboard or ChArUco views from an image folder, a video or an HDF5
// sequence -> calibration YAML (K, dist, image_size, residuals) + coverage/residual figure.
//
//   calibrate_camera views/ --board charuco --squares-x 9 --squares-y 6 --square 0.02
//       --marker 0.015 --out camera.yaml      # also writes camera.png
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "board_options.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/pose_import.hpp"

using namespace lapfov;

namespace {

constexpr char kAbout[] =
    R"(calibrate_camera: board views (image folder, video or HDF5 sequence) -> camera calibration
YAML (K [px], dist, image_size, RMS and per-view reprojection error) and a coverage/residual
figure. Refuses too few or degenerate views (repeated, fronto-parallel, corners in one region).)";

struct Options {
  std::string input, out, figure, truth, distortion = "k1k2p1p2";
  std::vector<std::string> sequences;
  tools::BoardArgs board;
  data::CameraCalibrationOptions cal;
  data::CollectOptions collect;
  bool live = false;
  double min_tilt_deg = data::CameraCalibrationOptions{}.min_tilt_spread_rad * 180.0 / M_PI;
};

void add_options(CLI::App& cli, Options& o) {
  cli.add_option("input", o.input,
                 "image folder, video file or HDF5 sequence file; with --live a camera: device "
                 "index, /dev/videoN or a GStreamer pipeline")
      ->required();
  cli.add_flag("--live", o.live,
               "the input is a live camera (data::open_camera); needs --max-views or "
               "--max-frames");
  cli.add_option("--out", o.out, "calibration YAML to write")->required();
  cli.add_option("--figure", o.figure, "coverage/residual PNG (default: --out with .png)");
  tools::add_board_options(cli, o.board);
  cli.add_option("--distortion", o.distortion,
                 "distortion terms to estimate: none | k1k2 | k1k2p1p2 | k1k2p1p2k3");
  cli.add_option("--every", o.collect.every, "use every N-th frame")->check(CLI::PositiveNumber);
  lapfov::app::add_option_rows(
      cli,
      {{"--max-views", &o.collect.max_views, "stop after this many views with the board (0 = all)"},
       {"--max-frames", &o.collect.max_frames, "stop after looking at this many frames (0 = all)"},
       {"--sequence", &o.sequences, "HDF5: sequences to read (default: all)"},
       {"--min-views", &o.cal.min_views, "refuse fewer distinct views"},
       {"--min-coverage", &o.cal.min_coverage,
        "refuse corners covering less of the image (share of an 8x6 cell grid)"},
       {"--min-tilt-deg", &o.min_tilt_deg,
        "refuse views whose board orientations differ by less than this [deg]"},
       {"--truth", &o.truth,
        "calibration YAML with the true K (synthetic views): print the errors"}});
  app::mark_paths(cli, app::PathRole::kRead, {"input", "--truth"});
  app::mark_paths(cli, app::PathRole::kWrite, {"--out", "--figure"});
}

int run(Options o) {
  const core::CalibrationBoard board = tools::board_from(o.board);
  app::require_parent_folder("--out", o.out);
  app::require_parent_folder("--figure", o.figure);
  o.cal.distortion = core::enum_parse<data::DistortionModel>(
      o.distortion, data::kDistortionModelNames, "--distortion");
  o.cal.min_tilt_spread_rad = o.min_tilt_deg * M_PI / 180.0;
  const std::string figure =
      o.figure.empty() ? std::filesystem::path(o.out).replace_extension(".png").string() : o.figure;
  std::unique_ptr<data::FrameSource> src;
  if (o.live) {
    if (o.collect.max_views <= 0 && o.collect.max_frames <= 0)
      throw std::invalid_argument("--live: give --max-views or --max-frames");
    src = data::open_camera(o.input);
  } else {
    data::RecordingOptions ro;
    ro.hdf5.sequences = o.sequences;
    src = data::open_recording(o.input, ro);
  }
  const auto got = data::collect_board_views(*src, board, o.collect, &std::cerr);
  const auto cal = data::calibrate_camera(got.views, got.image_size, board, o.cal);
  data::write_calibration_yaml(o.out, {cal.camera, std::nullopt, &cal, nullptr, {}});
  const cv::Mat fig = data::calibration_figure(
      got.views, got.image_size, cal.per_view_rms_px, cal.rms_px,
      "calibrate_camera: " + board.describe() + ", " + std::to_string(got.views.size()) + " views");
  if (!cv::imwrite(figure, fig)) throw std::runtime_error(figure + ": cannot write figure");
  const auto& c = cal.camera;
  std::printf("%zu views of %ld frames read; RMS reprojection %.4f px; coverage %.0f%%\n",
              got.views.size(), got.frames_read, cal.rms_px, 100 * cal.coverage);
  std::printf("fx %.4f fy %.4f cx %.4f cy %.4f px; dist %.6f %.6f %.6f %.6f %.6f\n", c.fx, c.fy,
              c.cx, c.cy, c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
  if (!o.truth.empty()) {
    const auto t = data::read_calibration_yaml(o.truth, false);
    const double e[4] = {c.fx / t.K(0, 0) - 1, c.fy / t.K(1, 1) - 1, c.cx / t.K(0, 2) - 1,
                         c.cy / t.K(1, 2) - 1};
    double worst = 0;
    for (double x : e) worst = std::max(worst, std::abs(x));
    std::printf("vs truth: fx %+.3f%% fy %+.3f%% cx %+.3f%% cy %+.3f%% (worst %.3f%%)\n",
                100 * e[0], 100 * e[1], 100 * e[2], 100 * e[3], 100 * worst);
  }
  std::printf("wrote %s and %s\n", o.out.c_str(), figure.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return app::tool_main<Options>(argc, argv, {"calibrate_camera", kAbout}, add_options, run);
}
