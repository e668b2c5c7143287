// calibrate_hand_eye: pose-logged views of a fixed board (image folder or video + pose CSV, or an
// HDF5 sequence with T_base_ee) + the camera calibration -> T_ee_cam by cv::calibrateHandEye.
// Every method is scored by the board-reprojection residual; the best goes into the YAML.
//
//   calibrate_hand_eye views/ --poses poses.csv --camera camera.yaml --out calib.yaml
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

#include "board_options.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/pose_import.hpp"

using namespace lapfov;

namespace {

constexpr char kAbout[] =
    R"(calibrate_hand_eye: pose-logged views of a fixed board -> T_ee_cam [m]. Every
cv::calibrateHandEye method (tsai, park, horaud, andreff, daniilidis) is scored by the board
reprojection residual through the logged flange poses; the best is written with K, dist,
image_size and the residuals. Refuses pure translation and rotations about one axis.)";

struct Options {
  std::string input, poses, camera, out, figure, truth;
  std::vector<std::string> sequences;
  tools::BoardArgs board;
  data::HandEyeOptions he;
  int every = 1;
  double dt_s = 1.0 / 30.0;
  double min_rot_deg = data::HandEyeOptions{}.min_rotation_rad * 180.0 / M_PI;
  double min_axis_deg = data::HandEyeOptions{}.min_axis_spread_rad * 180.0 / M_PI;
};

void add_options(CLI::App& cli, Options& o) {
  cli.add_option("input", o.input,
                 "image folder, video file or HDF5 sequence file (with T_base_ee)")
      ->required();
  cli.add_option("--poses", o.poses,
                 "pose CSV (T_base_ee), one row per frame (read_pose_csv: t,x,y,z,qx,qy,qz,qw or "
                 "[t,]T_base_ee_00..33); required unless the input is an HDF5 sequence");
  cli.add_option("--camera", o.camera, "camera calibration YAML (K, dist; calibrate_camera)")
      ->required();
  cli.add_option("--out", o.out, "calibration YAML to write (K, dist, image_size, T_ee_cam)")
      ->required();
  cli.add_option("--figure", o.figure, "coverage/residual PNG (default: --out with .png)");
  tools::add_board_options(cli, o.board);
  cli.add_option("--every", o.every, "use every N-th frame")->check(CLI::PositiveNumber);
  lapfov::app::add_option_rows(
      cli, {{"--sequence", &o.sequences, "HDF5: sequences to read (default: all)"},
            {"--dt", &o.dt_s, "frame period for 16-value pose rows without time [s]"},
            {"--min-views", &o.he.min_views, "refuse fewer views with the board"},
            {"--min-rotation-deg", &o.min_rot_deg,
             "refuse motion whose largest rotation between views is below this [deg]"},
            {"--min-axis-spread-deg", &o.min_axis_deg,
             "refuse rotations whose axes spread by less than this [deg]"},
            {"--truth", &o.truth,
             "calibration YAML with the true T_ee_cam (synthetic views): print the errors"}});
  app::mark_paths(cli, app::PathRole::kRead, {"input", "--poses", "--camera", "--truth"});
  app::mark_paths(cli, app::PathRole::kWrite, {"--out", "--figure"});
}

// The camera model of the calibration file, for frames of `size`.
core::PinholeCamera camera_from(const std::string& path, cv::Size size, const std::string& input) {
  const data::Calibration c = data::read_calibration_yaml(path, false);
  if (c.image_width > 0 && (c.image_width != size.width || c.image_height != size.height))
    throw data::DataError(path + ": image_size " + std::to_string(c.image_width) + "x" +
                          std::to_string(c.image_height) + " but " + input + " has " +
                          std::to_string(size.width) + "x" + std::to_string(size.height) +
                          " frames");
  if (c.dist.size() > 5)
    throw data::DataError(path + ": dist: more than the 5 terms k1 k2 p1 p2 k3");
  core::PinholeCamera camera = core::PinholeCamera::from_K(c.K, size.width, size.height);
  for (size_t k = 0; k < c.dist.size(); ++k) camera.dist[k] = c.dist[k];
  return camera;
}

void print_methods(const data::HandEyeCalibration& he, const std::string& truth_path) {
  data::Calibration t;
  if (!truth_path.empty()) t = data::read_calibration_yaml(truth_path);
  std::printf("%-11s %12s%s\n", "method", "reproj [px]",
              truth_path.empty() ? "" : "   rot err [deg]  trans err [mm]");
  for (const auto& m : he.methods) {
    const char* name = core::enum_name(m.method, data::kHandEyeMethodNames);
    if (!m.ok) {
      std::printf("%-11s failed: %s\n", name, m.error.c_str());
      continue;
    }
    std::printf("%-11s %12.4f", name, m.rms_px);
    if (!truth_path.empty()) {
      const Eigen::Matrix4d d = core::inverse(t.T_ee_cam) * m.T_ee_cam;
      std::printf(
          "   %14.4f  %14.4f", core::rotation_angle(d.topLeftCorner<3, 3>()) * 180 / M_PI,
          (m.T_ee_cam.topRightCorner<3, 1>() - t.T_ee_cam.topRightCorner<3, 1>()).norm() * 1e3);
    }
    std::printf("%s\n", &m == &he.best_result() ? "   <- best" : "");
  }
}

int run(Options o) {
  const core::CalibrationBoard board = tools::board_from(o.board);
  app::require_parent_folder("--out", o.out);
  app::require_parent_folder("--figure", o.figure);
  o.he.min_rotation_rad = o.min_rot_deg * M_PI / 180.0;
  o.he.min_axis_spread_rad = o.min_axis_deg * M_PI / 180.0;
  const std::string figure =
      o.figure.empty() ? std::filesystem::path(o.out).replace_extension(".png").string() : o.figure;
  if (!data::is_hdf5_file(o.input) && o.poses.empty())
    throw std::invalid_argument("--poses: required for a folder or video input");
  std::vector<data::TimedPose> poses;
  if (!o.poses.empty()) poses = data::read_pose_csv(o.poses, o.dt_s);
  data::RecordingOptions ro;
  ro.hdf5.sequences = o.sequences;
  auto src = data::open_recording(o.input, ro);
  if (!poses.empty() && src->frame_count() >= 0 &&
      static_cast<long>(poses.size()) != src->frame_count())
    throw data::DataError(o.poses + ": frame-count mismatch: " + std::to_string(poses.size()) +
                          " poses for " + std::to_string(src->frame_count()) + " frames in " +
                          o.input);
  const core::PinholeCamera camera = camera_from(o.camera, src->frame_size(), o.input);

  const auto got = data::collect_board_views(*src, board, {o.every, 0, 0}, &std::cerr);
  std::vector<Eigen::Matrix4d> T_base_ee;
  if (!poses.empty()) {
    for (long i : got.frame_index) {
      if (i >= static_cast<long>(poses.size()))
        throw data::DataError(o.poses + ": no pose for frame " + std::to_string(i));
      T_base_ee.push_back(poses[i].T_base_ee);
    }
  } else {
    if (got.T_base_ee.size() != got.views.size())
      throw data::DataError(o.input + ": the frames carry no T_base_ee; give --poses");
    T_base_ee = got.T_base_ee;
  }
  const auto he = data::calibrate_hand_eye(got.views, T_base_ee, camera, o.he);
  const auto& best = he.best_result();
  data::write_calibration_yaml(o.out, {camera, best.T_ee_cam, nullptr, &he, o.camera});
  const cv::Mat fig = data::calibration_figure(
      got.views, src->frame_size(), best.per_view_rms_px, best.rms_px,
      std::string("calibrate_hand_eye: ") +
          core::enum_name(best.method, data::kHandEyeMethodNames) + ", " +
          std::to_string(got.views.size()) + " views, board reprojection through T_base_ee");
  if (!cv::imwrite(figure, fig)) throw std::runtime_error(figure + ": cannot write figure");
  std::printf("%zu views; largest rotation %.1f deg, rotation axes spread %.1f deg\n",
              got.views.size(), he.max_rotation_rad * 180 / M_PI, he.axis_spread_rad * 180 / M_PI);
  print_methods(he, o.truth);
  std::printf("wrote %s (T_ee_cam by %s) and %s\n", o.out.c_str(),
              core::enum_name(best.method, data::kHandEyeMethodNames), figure.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return app::tool_main<Options>(argc, argv, {"calibrate_hand_eye", kAbout}, add_options, run);
}
