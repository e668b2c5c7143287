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
#include "lapfov/app/cli.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/pose_import.hpp"

using namespace lapfov;

int main(int argc, char** argv) {
  app::silence_video_decoder_logs();
  CLI::App cli{
      "calibrate_hand_eye: pose-logged views of a fixed board -> T_ee_cam [m] (every "
      "cv::calibrateHandEye method compared by board reprojection; the best is written "
      "with K, dist and the residuals)",
      "calibrate_hand_eye"};
  app::add_config_option(cli);
  std::string input, poses_path, camera_path, out, figure, truth;
  std::vector<std::string> sequences;
  tools::BoardArgs board_args;
  data::HandEyeOptions opt;
  int every = 1;
  double dt_s = 1.0 / 30.0;
  double min_rot_deg = opt.min_rotation_rad * 180.0 / M_PI;
  double min_axis_deg = opt.min_axis_spread_rad * 180.0 / M_PI;
  cli.add_option("input", input, "image folder, video file or HDF5 sequence file (with T_base_ee)")
      ->required();
  cli.add_option("--poses", poses_path,
                 "pose CSV (T_base_ee), one row per frame: t,x,y,z,qx,qy,qz,qw or 16/17 values; "
                 "required unless the input is an HDF5 sequence");
  cli.add_option("--camera", camera_path, "camera calibration YAML (K, dist; calibrate_camera)")
      ->required();
  cli.add_option("--out", out, "calibration YAML to write (K, dist, image_size, T_ee_cam)")
      ->required();
  cli.add_option("--figure", figure, "coverage/residual PNG (default: --out with .png)");
  tools::add_board_options(cli, board_args);
  cli.add_option("--every", every, "use every N-th frame")->check(CLI::PositiveNumber);
  cli.add_option("--sequence", sequences, "HDF5: sequences to read (default: all)");
  cli.add_option("--dt", dt_s, "frame period for 16-value pose rows without time [s]");
  cli.add_option("--min-views", opt.min_views, "refuse fewer views with the board");
  cli.add_option("--min-rotation-deg", min_rot_deg,
                 "refuse motion whose largest rotation between views is below this [deg]");
  cli.add_option("--min-axis-spread-deg", min_axis_deg,
                 "refuse rotations whose axes spread by less than this [deg]");
  cli.add_option("--truth", truth,
                 "calibration YAML with the true T_ee_cam (synthetic views): print the errors");
  return app::run_main(cli, argc, argv, [&] {
    const core::CalibrationBoard board = tools::board_from(board_args);
    opt.min_rotation_rad = min_rot_deg * M_PI / 180.0;
    opt.min_axis_spread_rad = min_axis_deg * M_PI / 180.0;
    if (figure.empty()) figure = std::filesystem::path(out).replace_extension(".png").string();
    const data::Calibration cam_file = data::read_calibration_yaml(camera_path, false);
    data::RecordingOptions ro;
    ro.hdf5.sequences = sequences;
    const bool h5 = data::is_hdf5_file(input);
    if (!h5 && poses_path.empty())
      throw std::invalid_argument("--poses: required for a folder or video input");
    std::vector<data::TimedPose> poses;
    if (!poses_path.empty()) poses = data::read_pose_csv(poses_path, dt_s);
    auto src = data::open_recording(input, ro);
    if (!poses.empty() && src->frame_count() >= 0 &&
        static_cast<long>(poses.size()) != src->frame_count())
      throw data::DataError(poses_path + ": frame-count mismatch: " + std::to_string(poses.size()) +
                            " poses for " + std::to_string(src->frame_count()) + " frames in " +
                            input);
    const cv::Size size = src->frame_size();
    if (cam_file.image_width > 0 &&
        (cam_file.image_width != size.width || cam_file.image_height != size.height))
      throw data::DataError(camera_path + ": image_size " + std::to_string(cam_file.image_width) +
                            "x" + std::to_string(cam_file.image_height) + " but " + input +
                            " has " + std::to_string(size.width) + "x" +
                            std::to_string(size.height) + " frames");
    core::PinholeCamera camera = core::PinholeCamera::from_K(cam_file.K, size.width, size.height);
    for (size_t k = 0; k < cam_file.dist.size() && k < 5; ++k) camera.dist[k] = cam_file.dist[k];
    if (cam_file.dist.size() > 5)
      throw data::DataError(camera_path + ": dist: more than the 5 terms k1 k2 p1 p2 k3");

    auto got = data::collect_board_views(*src, board, every, 0, &std::cerr);
    std::vector<Eigen::Matrix4d> T_base_ee;
    if (!poses.empty()) {
      for (long i : got.frame_index) {
        if (i >= static_cast<long>(poses.size()))
          throw data::DataError(poses_path + ": no pose for frame " + std::to_string(i));
        T_base_ee.push_back(poses[i].T_base_ee);
      }
    } else {
      if (got.T_base_ee.size() != got.views.size())
        throw data::DataError(input + ": the frames carry no T_base_ee; give --poses");
      T_base_ee = got.T_base_ee;
    }
    const auto he = data::calibrate_hand_eye(got.views, T_base_ee, camera, opt);
    const auto& best = he.best_result();
    data::write_calibration_yaml(out, {camera, best.T_ee_cam, nullptr, &he, camera_path});
    const cv::Mat fig = data::calibration_figure(
        got.views, size, best.per_view_rms_px, best.rms_px,
        std::string("calibrate_hand_eye: ") +
            core::enum_name(best.method, data::kHandEyeMethodNames) + ", " +
            std::to_string(got.views.size()) + " views, board reprojection through T_base_ee");
    if (!cv::imwrite(figure, fig)) throw std::runtime_error(figure + ": cannot write figure");

    data::Calibration t;
    if (!truth.empty()) t = data::read_calibration_yaml(truth);
    std::printf("%zu views; largest rotation %.1f deg, rotation axes spread %.1f deg\n",
                got.views.size(), he.max_rotation_rad * 180 / M_PI,
                he.axis_spread_rad * 180 / M_PI);
    std::printf("%-11s %12s%s\n", "method", "reproj [px]",
                truth.empty() ? "" : "   rot err [deg]  trans err [mm]");
    for (const auto& m : he.methods) {
      const char* name = core::enum_name(m.method, data::kHandEyeMethodNames);
      if (!m.ok) {
        std::printf("%-11s failed: %s\n", name, m.error.c_str());
        continue;
      }
      std::printf("%-11s %12.4f", name, m.rms_px);
      if (!truth.empty()) {
        const Eigen::Matrix4d d = core::inverse(t.T_ee_cam) * m.T_ee_cam;
        std::printf(
            "   %14.4f  %14.4f", core::rotation_angle(d.topLeftCorner<3, 3>()) * 180 / M_PI,
            (m.T_ee_cam.topRightCorner<3, 1>() - t.T_ee_cam.topRightCorner<3, 1>()).norm() * 1e3);
      }
      std::printf("%s\n", &m == &best ? "   <- best" : "");
    }
    std::printf("wrote %s (T_ee_cam by %s) and %s\n", out.c_str(),
                core::enum_name(best.method, data::kHandEyeMethodNames), figure.c_str());
    return 0;
  });
}
