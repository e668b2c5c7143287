#pragma once
// The calibration-board scene: a printed chessboard or ChArUco board (core::CalibrationBoard)
// seen through the pinhole camera model (core::PinholeCamera: K and optional OpenCV distortion)
// from an exact pose, so calibration tools are tested against ground truth. Each pixel is
// supersampled: every sample's ray is undistorted, intersected with the board plane and shaded
// from the board's texture (OpenCV's own ArUco marker drawings for ChArUco), then optics blur
// and sensor noise. Corner ground truth is core::PinholeCamera::project of the board points.
//
//   lapfov::sim::BoardRenderer r(board, {camera});
//   cv::Mat rgb;
//   r.render(T_cam_board, /*noise_seed=*/7, rgb);
//   const auto rig = lapfov::sim::make_board_rig(board, camera, T_ee_cam, {}, /*seed=*/1);
//   // rig.T_base_ee[i] * T_ee_cam * rig.T_cam_board(i) == rig.T_base_board
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lapfov/core/calibration_board.hpp"
#include "lapfov/core/camera.hpp"

namespace lapfov::sim {

struct BoardRenderOptions {
  core::PinholeCamera camera;  ///< K, image size and distortion of the rendered views
  int supersample = 3;         ///< samples per pixel side (3 = 9 rays per pixel)
  int texture_px_per_square = 120;
  double margin_squares = 0.75;       ///< white border around the pattern [squares]
  double black = 0.06, white = 0.88;  ///< printed reflectances
  double background = 0.22;           ///< what lies around the board
  double ambient = 0.35;              ///< share of light that does not depend on the board's tilt
  double blur_sigma_px = 0.5;         ///< optics blur [px]; 0 = none
  double noise_std = 0.01;            ///< additive Gaussian sensor noise (in [0,1] units); 0 = none
};

class BoardRenderer {
 public:
  /// Throws std::invalid_argument for an unusable board (core::CalibrationBoard::check).
  BoardRenderer(const core::CalibrationBoard& board, const BoardRenderOptions& options);
  const core::CalibrationBoard& board() const { return board_; }
  const BoardRenderOptions& options() const { return options_; }
  /// Board reflectance, CV_32F, texture_px_per_square px per square, with the white margin.
  const cv::Mat& texture() const { return texture_; }

  /// Renders the board seen from `T_cam_board` (pose of the board in the camera frame) into
  /// `rgb` (CV_8UC3, RGB). Deterministic for `noise_seed`.
  void render(const Eigen::Matrix4d& T_cam_board, std::uint64_t noise_seed, cv::Mat& rgb) const;

  /// Exact pixel of every inner corner (id order), distortion applied.
  std::vector<Eigen::Vector2d> corner_pixels(const Eigen::Matrix4d& T_cam_board) const;

 private:
  double reflectance(double bx, double by) const;
  core::CalibrationBoard board_;
  BoardRenderOptions options_;
  cv::Mat texture_;
  double px_per_m_ = 0.0, margin_px_ = 0.0;
  std::vector<cv::Vec2f> rays_;  ///< undistorted normalised ray of every sample, row-major
};

struct BoardViewOptions {
  double distance_min_m = 0.22, distance_max_m = 0.40;  ///< camera to board centre
  double tilt_min_rad = 0.17, tilt_max_rad = 0.70;      ///< viewing direction off the board normal
  double roll_max_rad = 0.6;                            ///< camera roll about its axis, either way
  double look_offset = 0.35;  ///< aim point off the board centre [fraction of its size]
  double margin_px = 12.0;    ///< every corner at least this far inside the image
};

/// `n` poses of the board in the camera frame (T_cam_board), each seeing every corner, the
/// board tilted and rolled at random, aimed off-centre so the corners cover the image.
/// Deterministic for `seed`; throws std::runtime_error if the camera cannot see the whole board.
std::vector<Eigen::Matrix4d> board_view_poses(const core::CalibrationBoard& board,
                                              const core::PinholeCamera& camera, int n,
                                              const BoardViewOptions& options, std::uint64_t seed);

/// A board fixed in the robot's base and an arm that carries the camera (hand-eye T_ee_cam)
/// through board_view_poses: T_base_ee[i] * T_ee_cam * T_cam_board[i] = T_base_board.
struct BoardRig {
  Eigen::Matrix4d T_base_board = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d T_ee_cam = Eigen::Matrix4d::Identity();
  std::vector<Eigen::Matrix4d> T_cam_board;  ///< per view
  std::vector<Eigen::Matrix4d> T_base_ee;    ///< per view, exact
};
BoardRig make_board_rig(const core::CalibrationBoard& board, const core::PinholeCamera& camera,
                        const Eigen::Matrix4d& T_ee_cam, int n, const BoardViewOptions& options,
                        std::uint64_t seed);

/// A logged pose: T * exp([dt; dr]) with every component of dt ~ N(0, sigma_m) and of
/// dr ~ N(0, sigma_rad) (robot-log noise on the flange pose).
Eigen::Matrix4d perturb_pose(const Eigen::Matrix4d& T, double sigma_m, double sigma_rad,
                             std::mt19937_64& rng);

}  // namespace lapfov::sim
