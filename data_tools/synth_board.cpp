// synth_board: rendered views of a calibration board with exact ground truth, for testing
// calibrate_camera and calibrate_hand_eye: DIR/images/view_NNN.png, DIR/poses.csv (the logged
// flange pose of each view, optionally noisy) and DIR/truth.yaml (the true K, dist, image_size
// and T_ee_cam, in the calibration YAML format).
//
//   synth_board --out board_views --board charuco --views 20 --dist -0.12,0.03,0,0,0
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "board_options.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/sim/board_scene.hpp"
#include "lapfov/sim/scenario.hpp"

using namespace lapfov;

namespace {

constexpr char kAbout[] =
    R"(synth_board: rendered calibration-board views with exact K, distortion, poses and
hand-eye (ground truth for calibrate_camera / calibrate_hand_eye). Writes OUT/images/view_NNN.png,
OUT/poses.csv (logged T_base_ee per view, t,x,y,z,qx,qy,qz,qw; optional noise) and
OUT/truth.yaml (the true K, dist, image_size and T_ee_cam, in the calibration YAML format).)";

struct Options {
  std::string out, h5, pattern = "views";
  tools::BoardArgs board;
  int views = 20, width = 640, height = 480;
  unsigned seed = 1;
  double hfov_deg = 60.0, aspect = 1.0, cx_off = 0.0, cy_off = 0.0;
  double noise_mm = 0.0, noise_deg = 0.0;
  std::vector<double> dist = {0, 0, 0, 0, 0};
  sim::BoardRenderOptions render;
  sim::BoardViewOptions view;
};

void add_options(CLI::App& cli, Options& o) {
  cli.add_option("--out", o.out, "output folder")->required();
  tools::add_board_options(cli, o.board);
  cli.add_option("--views", o.views, "number of views")->check(CLI::PositiveNumber);
  lapfov::app::add_option_rows(
      cli, {{"--pattern", &o.pattern,
             "views: random tilted views (camera calibration and hand-eye) | flat: the board "
             "fronto-parallel in every view | translate: one orientation, the camera only "
             "translates | one-axis: rotations about one axis only"},
            {"--width", &o.width, "image width [px]"},
            {"--height", &o.height, "image height [px]"},
            {"--hfov-deg", &o.hfov_deg, "horizontal field of view [deg]"},
            {"--aspect", &o.aspect, "fy / fx"},
            {"--cx-offset", &o.cx_off, "principal point offset from the image centre, x [px]"},
            {"--cy-offset", &o.cy_off, "principal point offset from the image centre, y [px]"}});
  cli.add_option("--dist", o.dist, "distortion k1,k2,p1,p2,k3 (OpenCV order)")
      ->delimiter(',')
      ->expected(5);
  lapfov::app::add_option_rows(
      cli,
      {{"--distance-min", &o.view.distance_min_m, "camera to board centre, nearest [m]"},
       {"--distance-max", &o.view.distance_max_m, "camera to board centre, farthest [m]"},
       {"--pose-noise-mm", &o.noise_mm, "std of each logged flange translation component [mm]"},
       {"--pose-noise-deg", &o.noise_deg, "std of each logged flange rotation component [deg]"},
       {"--image-noise", &o.render.noise_std, "sensor noise std (in [0,1] units)"},
       {"--seed", &o.seed, "random seed (same seed = same views)"},
       {"--h5", &o.h5,
        "also write the views as an HDF5 sequence file (lapfov.sequence/1: images, logged "
        "T_base_ee, K, dist, the true T_ee_cam)"}});
  app::mark_paths(cli, app::PathRole::kWrite, {"--out", "--h5"});
}

// Degenerate sets, for the tools' refusals: one tilted view, then varied by `pattern`.
void degenerate_views(const core::CalibrationBoard& board, const std::string& pattern, int n,
                      unsigned seed, double distance_m, sim::BoardRig& rig) {
  const Eigen::Matrix4d T0 = rig.T_cam_board[0];
  rig.T_cam_board.clear();
  rig.T_base_ee.clear();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix4d T = T0;
    if (pattern == "flat") {
      // The board's centre on the optical axis (give or take 2 cm), rolled about it.
      const Eigen::Matrix3d R = core::exp_so3(Eigen::Vector3d(0, 0, 0.3 * u(rng)));
      const Eigen::Vector3d centre(0.5 * board.width_m(), 0.5 * board.height_m(), 0.0);
      const Eigen::Vector3d at(0.02 * u(rng), 0.02 * u(rng), distance_m * (1.0 + 0.1 * u(rng)));
      T = core::make_transform(R, at - R * centre);
    } else if (pattern == "translate") {
      T.topRightCorner<3, 1>() += Eigen::Vector3d(0.02 * u(rng), 0.02 * u(rng), 0.03 * u(rng));
    } else {  // one-axis: the camera turns about its optical axis only
      T = core::make_transform(core::exp_so3(Eigen::Vector3d(0, 0, 0.5 * u(rng))),
                               Eigen::Vector3d::Zero()) *
          T;
    }
    rig.T_cam_board.push_back(T);
    rig.T_base_ee.push_back(rig.T_base_board * core::inverse(T) * core::inverse(rig.T_ee_cam));
  }
}

int run(Options o) {
  const core::CalibrationBoard board = tools::board_from(o.board);
  if (o.pattern != "views" && o.pattern != "flat" && o.pattern != "translate" &&
      o.pattern != "one-axis")
    throw std::invalid_argument("--pattern must be views|flat|translate|one-axis, got '" +
                                o.pattern + "'");
  if (o.width < 32 || o.height < 32)
    throw std::invalid_argument("--width/--height: at least 32 px, got " + std::to_string(o.width) +
                                "x" + std::to_string(o.height));
  if (!(o.hfov_deg > 10.0 && o.hfov_deg < 150.0))
    throw std::invalid_argument("--hfov-deg must be in (10, 150), got " +
                                std::to_string(o.hfov_deg));
  if (!(o.aspect > 0.5 && o.aspect < 2.0))
    throw std::invalid_argument("--aspect (fy / fx) must be in (0.5, 2)");
  if (!(o.view.distance_min_m > 0.0 && o.view.distance_min_m <= o.view.distance_max_m))
    throw std::invalid_argument("need 0 < --distance-min <= --distance-max");
  core::PinholeCamera cam =
      core::PinholeCamera::from_hfov(o.width, o.height, o.hfov_deg * M_PI / 180.0);
  cam.fy = cam.fx * o.aspect;
  cam.cx += o.cx_off;
  cam.cy += o.cy_off;
  for (int k = 0; k < 5; ++k) cam.dist[k] = o.dist[k];
  o.render.camera = cam;
  const Eigen::Matrix4d T_ee_cam = sim::default_T_ee_cam();
  sim::BoardRig rig;
  try {
    rig = sim::make_board_rig(board, cam, T_ee_cam, o.pattern == "views" ? o.views : 1, o.view,
                              o.seed);
  } catch (const std::runtime_error& e) {  // no view fits: the flags asked for the impossible
    throw std::invalid_argument(e.what());
  }
  if (o.pattern != "views")
    degenerate_views(board, o.pattern, o.views, o.seed,
                     0.5 * (o.view.distance_min_m + o.view.distance_max_m), rig);

  namespace fs = std::filesystem;
  fs::create_directories(fs::path(o.out) / "images");
  sim::BoardRenderer renderer(board, o.render);
  app::CsvWriter csv((fs::path(o.out) / "poses.csv").string(),
                     {"t", "x", "y", "z", "qx", "qy", "qz", "qw"});
  std::mt19937_64 noise_rng(o.seed * 7919ULL + 1);
  std::unique_ptr<data::SequenceWriter> seq;
  if (!o.h5.empty()) {
    app::require_parent_folder("--h5", o.h5);
    seq = std::make_unique<data::SequenceWriter>(o.h5);
    seq->begin_sequence(data::camera_sequence_meta("board", o.views, cam, T_ee_cam));
  }
  core::Progress prog(o.views, "rendering", "views", std::cerr);
  cv::Mat rgb, bgr;
  for (int i = 0; i < o.views; ++i) {
    renderer.render(rig.T_cam_board[i], o.seed * 1000ULL + i + 1, rgb);
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    char name[32];
    std::snprintf(name, sizeof name, "view_%03d.png", i);
    const std::string path = (fs::path(o.out) / "images" / name).string();
    if (!cv::imwrite(path, bgr)) throw std::runtime_error(path + ": cannot write");
    const Eigen::Matrix4d T = sim::perturb_pose(rig.T_base_ee[i], o.noise_mm * 1e-3,
                                                o.noise_deg * M_PI / 180.0, noise_rng);
    const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
    csv.row({i * 1.0, T(0, 3), T(1, 3), T(2, 3), q.x(), q.y(), q.z(), q.w()});
    if (seq) {
      data::Frame f;
      f.image = rgb;
      f.T_base_ee = T;
      f.timestamp_s = i * 1.0;
      seq->append(f);
    }
    prog.advance();
  }
  prog.finish();
  if (seq) {
    seq->end_sequence();
    seq->close();
  }
  data::write_calibration_yaml((fs::path(o.out) / "truth.yaml").string(),
                               {cam, T_ee_cam, nullptr, nullptr, {}});
  std::printf("wrote %d views of %s to %s (fx %.2f fy %.2f cx %.2f cy %.2f px)\n", o.views,
              board.describe().c_str(), o.out.c_str(), cam.fx, cam.fy, cam.cx, cam.cy);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return app::tool_main<Options>(argc, argv, {"synth_board", kAbout}, add_options, run);
}
