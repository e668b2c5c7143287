#pragma once
// Camera and hand-eye calibration from views of a planar board (core::CalibrationBoard), and the
// calibration YAML they produce (SPEC §3; read back by data::read_calibration_yaml).
//
//   std::vector<lapfov::data::BoardView> views;        // one per frame the board was found in
//   lapfov::data::BoardView v;
//   if (lapfov::data::detect_board(rgb, board, v)) views.push_back(v);
//   const auto cam = lapfov::data::calibrate_camera(views, image_size, {});  // K, dist, residuals
//   const auto he = lapfov::data::calibrate_hand_eye(views, T_base_ee, cam.camera, {});
//   lapfov::data::write_calibration_yaml("calib.yaml",
//                                      {cam.camera, he.best_result().T_ee_cam, &cam, &he, {}});
//
// Refusals (too few views, degenerate views or motion) are data::DataError with one line.
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lapfov/core/calibration_board.hpp"
#include "lapfov/core/camera.hpp"

namespace lapfov::data {

/// The board as found in one image: corner pixels with their ids and board-frame positions.
struct BoardView {
  std::string name;  ///< where it came from (file, frame index), for reports
  std::vector<cv::Point2f> image_points;
  std::vector<cv::Point3f> object_points;  ///< [m], board frame
  std::vector<int> ids;                    ///< core::CalibrationBoard corner numbering
};

/// Finds the board in an RGB (or grey) image. Chessboard: every inner corner, ordered by id
/// (the printed colours fix the order; core::CalibrationBoard::check's parity rule). ChArUco:
/// the corners interpolated from the detected markers, at least `min_charuco_corners`.
/// False when the board is not found. Throws DataError for an unusable board description.
bool detect_board(const cv::Mat& image, const core::CalibrationBoard& board, BoardView& out,
                  int min_charuco_corners = 8);

class FrameSource;

/// Which frames collect_board_views looks at.
struct CollectOptions {
  int every = 1;        ///< every N-th frame
  int max_views = 0;    ///< stop after this many views with the board (0 = no limit)
  long max_frames = 0;  ///< stop after this many frames looked at (0 = no limit)
};

/// The views a source gives: the board found in the frames `CollectOptions` picks, named
/// "frame N", with the frame's logged flange pose where the source has one. A recording is read
/// to its end (or the limits); a live camera (FrameSource::recorded() false) until the limits,
/// and a failed grab there is a DataError.
struct CollectedViews {
  std::vector<BoardView> views;
  std::vector<long> frame_index;           ///< per view
  std::vector<Eigen::Matrix4d> T_base_ee;  ///< per view, when every frame had a pose
  long frames_read = 0;                    ///< frames looked at
  cv::Size image_size;
};
/// Progress (rate, ETA) goes to `log` when given. Throws DataError if the frame size changes.
CollectedViews collect_board_views(FrameSource& source, const core::CalibrationBoard& board,
                                   const CollectOptions& options = {}, std::ostream* log = nullptr);

enum class DistortionModel { kNone = 0, kK1K2 = 1, kK1K2P1P2 = 2, kK1K2P1P2K3 = 3 };
inline constexpr const char* kDistortionModelNames[] = {"none", "k1k2", "k1k2p1p2", "k1k2p1p2k3"};

struct CameraCalibrationOptions {
  int min_views = 8;           ///< fewer distinct views are refused
  double duplicate_px = 2.0;   ///< views whose corners all moved less than this count once [px]
  double min_coverage = 0.30;  ///< share of the coverage grid's cells holding a corner
  int coverage_cells_x = 8, coverage_cells_y = 6;
  /// The board's orientation must vary: the largest angle between two views' board normals.
  double min_tilt_spread_rad = 10.0 * M_PI / 180.0;
  DistortionModel distortion = DistortionModel::kK1K2P1P2;
};

struct CameraCalibration {
  core::PinholeCamera camera;  ///< K, image size, distortion (OpenCV order, unused terms 0)
  int dist_terms = 0;          ///< how many distortion terms were estimated (0, 2, 4 or 5)
  double rms_px = 0.0;         ///< over every corner of every view
  std::vector<double> per_view_rms_px;
  std::vector<std::string> view_names;
  std::vector<Eigen::Matrix4d> T_cam_board;  ///< per view
  double coverage = 0.0;                     ///< share of grid cells with a corner
  double tilt_spread_rad = 0.0;              ///< the orientation check's measure
  std::string board;                         ///< core::CalibrationBoard::describe
  DistortionModel distortion = DistortionModel::kK1K2P1P2;
};

/// Share of a cells_x x cells_y grid over the image in which at least one corner lies.
double board_coverage(const std::vector<BoardView>& views, cv::Size image_size, int cells_x,
                      int cells_y);

/// Checks the views (count, distinct views, coverage, orientation spread) and calibrates K and
/// the distortion (cv::calibrateCamera). Throws DataError naming the failed check.
CameraCalibration calibrate_camera(const std::vector<BoardView>& views, cv::Size image_size,
                                   const core::CalibrationBoard& board,
                                   const CameraCalibrationOptions& options = {});

/// Pose of the board in the camera frame from one view (cv::solvePnP); `rms_px` (optional):
/// the view's reprojection error.
Eigen::Matrix4d board_pose(const BoardView& view, const core::PinholeCamera& camera,
                           double* rms_px = nullptr);

/// RMS distance [px] between the view's corners and the board points projected from T_cam_board.
double reprojection_rms(const BoardView& view, const core::PinholeCamera& camera,
                        const Eigen::Matrix4d& T_cam_board);

enum class HandEyeMethod { kTsai = 0, kPark = 1, kHoraud = 2, kAndreff = 3, kDaniilidis = 4 };
inline constexpr const char* kHandEyeMethodNames[] = {"tsai", "park", "horaud", "andreff",
                                                      "daniilidis"};

struct HandEyeOptions {
  int min_views = 5;
  /// Pure translation is refused: some pair of flange poses must differ by at least this.
  double min_rotation_rad = 5.0 * M_PI / 180.0;
  /// One rotation axis is refused: the axes of the relative rotations (those above
  /// min_rotation_rad) must spread by at least this.
  double min_axis_spread_rad = 10.0 * M_PI / 180.0;
};

struct HandEyeMethodResult {
  HandEyeMethod method = HandEyeMethod::kTsai;
  bool ok = false;
  std::string error;  ///< why the method failed (ok = false)
  Eigen::Matrix4d T_ee_cam = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d T_base_board = Eigen::Matrix4d::Identity();  ///< mean over the views
  double rms_px = 0.0;  ///< board reprojection through T_base_ee, T_ee_cam and T_base_board
  std::vector<double> per_view_rms_px;
};

struct HandEyeCalibration {
  std::vector<HandEyeMethodResult> methods;              ///< every method, in HandEyeMethod order
  int best = -1;                                         ///< index of the lowest rms_px
  double max_rotation_rad = 0.0, axis_spread_rad = 0.0;  ///< the motion checks' measures
  std::vector<std::string> view_names;
  const HandEyeMethodResult& best_result() const { return methods.at(static_cast<size_t>(best)); }
};

/// Throws DataError "degenerate motion: ..." for too few poses, pure translation or a single
/// rotation axis; otherwise returns the two measures (largest rotation, axis spread).
void check_hand_eye_motion(const std::vector<Eigen::Matrix4d>& T_base_ee,
                           const HandEyeOptions& options, double* max_rotation_rad,
                           double* axis_spread_rad);

/// T_ee_cam from board views and the flange poses they were taken at (cv::calibrateHandEye,
/// every method), each scored by the board-reprojection residual; `best` is the lowest.
HandEyeCalibration calibrate_hand_eye(const std::vector<BoardView>& views,
                                      const std::vector<Eigen::Matrix4d>& T_base_ee,
                                      const core::PinholeCamera& camera,
                                      const HandEyeOptions& options = {});

/// What goes into a calibration YAML: `K`, `dist`, `image_size`, optional `T_ee_cam`, and
/// `residuals`, with the maps `camera` (board, distortion_model,
/// views, rms_px, coverage, tilt_spread_deg, per_view_rms_px, view_names) and `hand_eye`
/// (method, views, rms_px, max_rotation_deg, axis_spread_deg, per_view_rms_px, view_names,
/// methods: {name: {rms_px} or {error}}).
struct CalibrationRecord {
  core::PinholeCamera camera;
  std::optional<Eigen::Matrix4d> T_ee_cam;                ///< written when set
  const CameraCalibration* camera_calibration = nullptr;  ///< residuals to record (optional)
  const HandEyeCalibration* hand_eye = nullptr;           ///< residuals to record (optional)
  std::string camera_calibration_from;  ///< else: a YAML whose `residuals: camera:` to copy
};
/// Writes the YAML (K 3x3 rows, dist list, image_size [w, h], T_ee_cam 4x4 rows). Throws
/// std::runtime_error if the file cannot be written.
void write_calibration_yaml(const std::string& path, const CalibrationRecord& record);

/// The coverage/residual figure (BGR, CV_8UC3): left, every view's corners over the image frame
/// with the coverage grid; right, per-view RMS reprojection error bars with the overall RMS.
cv::Mat calibration_figure(const std::vector<BoardView>& views, cv::Size image_size,
                           const std::vector<double>& per_view_rms_px, double rms_px,
                           const std::string& title, int cells_x = 8, int cells_y = 6);

}  // namespace lapfov::data
