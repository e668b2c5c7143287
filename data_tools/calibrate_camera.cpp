// calibrate_camera: chessboard or ChArUco views from an image folder, a video or an HDF5
// sequence -> calibration YAML (K, dist, image_size, residuals) + coverage/residual figure.
//
//   calibrate_camera views/ --board charuco --squares-x 9 --squares-y 6 --square 0.02
//       --marker 0.015 --out camera.yaml      # also writes camera.png
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

#include "board_options.hpp"
#include "lapfov/app/cli.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/pose_import.hpp"

using namespace lapfov;

int main(int argc, char** argv) {
  app::silence_video_decoder_logs();
  CLI::App cli{
      "calibrate_camera: board views (image folder, video or HDF5 sequence) -> camera "
      "calibration YAML (K [px], dist, image_size, RMS and per-view reprojection error) "
      "and a coverage/residual figure",
      "calibrate_camera"};
  app::add_config_option(cli);
  std::string input, out, figure, truth, distortion = "k1k2p1p2";
  std::vector<std::string> sequences;
  tools::BoardArgs board_args;
  data::CameraCalibrationOptions opt;
  int every = 1, max_views = 0;
  double min_tilt_deg = opt.min_tilt_spread_rad * 180.0 / M_PI;
  cli.add_option("input", input, "image folder, video file or HDF5 sequence file")->required();
  cli.add_option("--out", out, "calibration YAML to write")->required();
  cli.add_option("--figure", figure, "coverage/residual PNG (default: --out with .png)");
  tools::add_board_options(cli, board_args);
  cli.add_option("--distortion", distortion,
                 "distortion terms to estimate: none | k1k2 | "
                 "k1k2p1p2 | k1k2p1p2k3");
  cli.add_option("--every", every, "use every N-th frame")->check(CLI::PositiveNumber);
  cli.add_option("--max-views", max_views, "stop after this many views with the board (0 = all)");
  cli.add_option("--sequence", sequences, "HDF5: sequences to read (default: all)");
  cli.add_option("--min-views", opt.min_views, "refuse fewer distinct views");
  cli.add_option("--min-coverage", opt.min_coverage,
                 "refuse corners covering less of the image (share of an 8x6 cell grid)");
  cli.add_option("--min-tilt-deg", min_tilt_deg,
                 "refuse views whose board orientations differ by less than this [deg]");
  cli.add_option("--truth", truth,
                 "calibration YAML with the true K (synthetic views): print the errors");
  return app::run_main(cli, argc, argv, [&] {
    const core::CalibrationBoard board = tools::board_from(board_args);
    opt.distortion = core::enum_parse<data::DistortionModel>(
        distortion, data::kDistortionModelNames, "--distortion");
    opt.min_tilt_spread_rad = min_tilt_deg * M_PI / 180.0;
    if (figure.empty()) figure = std::filesystem::path(out).replace_extension(".png").string();
    data::RecordingOptions ro;
    ro.hdf5.sequences = sequences;
    auto src = data::open_recording(input, ro);
    const auto got = data::collect_board_views(*src, board, every, max_views, &std::cerr);
    const auto cal = data::calibrate_camera(got.views, got.image_size, board, opt);
    data::write_calibration_yaml(out, {cal.camera, std::nullopt, &cal, nullptr, {}});
    const cv::Mat fig =
        data::calibration_figure(got.views, got.image_size, cal.per_view_rms_px, cal.rms_px,
                                 "calibrate_camera: " + board.describe() + ", " +
                                     std::to_string(got.views.size()) + " views");
    if (!cv::imwrite(figure, fig)) throw std::runtime_error(figure + ": cannot write figure");
    const auto& c = cal.camera;
    std::printf("%zu views of %ld frames read; RMS reprojection %.4f px; coverage %.0f%%\n",
                got.views.size(), got.frames_read, cal.rms_px, 100 * cal.coverage);
    std::printf("fx %.4f fy %.4f cx %.4f cy %.4f px; dist %.6f %.6f %.6f %.6f %.6f\n", c.fx, c.fy,
                c.cx, c.cy, c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
    if (!truth.empty()) {
      const auto t = data::read_calibration_yaml(truth, false);
      const double e[4] = {c.fx / t.K(0, 0) - 1, c.fy / t.K(1, 1) - 1, c.cx / t.K(0, 2) - 1,
                           c.cy / t.K(1, 2) - 1};
      double worst = 0;
      for (double x : e) worst = std::max(worst, std::abs(x));
      std::printf("vs truth: fx %+.3f%% fy %+.3f%% cx %+.3f%% cy %+.3f%% (worst %.3f%%)\n",
                  100 * e[0], 100 * e[1], 100 * e[2], 100 * e[3], 100 * worst);
    }
    std::printf("wrote %s and %s\n", out.c_str(), figure.c_str());
    return 0;
  });
}
