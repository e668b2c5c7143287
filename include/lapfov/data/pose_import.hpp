#pragma once
// Importing a lab's own recordings: pose CSV + calibration YAML (+ images or a video) -> an HDF5
// sequence. The files are handed in by the caller (import_sequence).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lapfov/data/errors.hpp"

namespace lapfov::data {

struct TimedPose {
  double t_s = 0.0;
  Eigen::Matrix4d T_base_ee = Eigen::Matrix4d::Identity();
};

/// Reads a pose log (T_base_ee per frame; seconds and metres; docs/formats.md). Blank lines and
/// lines starting with '#' are skipped. A first line that is not all numbers is a header, and
/// columns are then read by name, in any order:
///   t,x,y,z,qx,qy,qz,qw                      (quaternion normalised, |q| must be near 1)
///   [t,]T_base_ee_00,...,T_base_ee_33        (row-major 4x4; without t, t = row * default_dt_s)
/// A header with an unknown, duplicated or missing column is refused, naming the columns. Without
/// a header the values must be in one of the default orders: 8 values t,x,y,z,qx,qy,qz,qw; 16
/// values m00..m33 (row-major, t = row index * default_dt_s); 17 values t,m00..m33.
/// Throws DataError naming the file and line for malformed, non-finite or non-rigid rows.
std::vector<TimedPose> read_pose_csv(const std::string& path, double default_dt_s = 1.0 / 30.0);

/// One annotated image point: pixel (x, y) on frame `frame` (0-based) of a video or sequence.
struct FramePoint {
  long frame = 0;
  double x = 0, y = 0;
};

/// Reads annotated image points (e.g. ground-truth instrument tips, several per frame allowed):
/// a CSV whose first row is the header `frame,x,y` (columns in any order, no other column), then
/// one point per row. '#' lines and blank lines are skipped. Throws DataError naming the file and
/// line for a bad header, a malformed row, a negative or fractional frame or a non-finite value,
/// and for a file with no point.
std::vector<FramePoint> read_point_csv(const std::string& path);

struct Calibration {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::vector<double> dist;
  Eigen::Matrix4d T_ee_cam = Eigen::Matrix4d::Identity();
  int image_width = 0, image_height = 0;  ///< image_size [px]; 0 when the file gives none
  bool has_T_ee_cam = false;  ///< false: a camera-only file, read with require_T_ee_cam = false
};

/// Reads a calibration YAML (docs/formats.md): `K` (3x3 nested list, 9 values row-major, or
/// OpenCV's {rows, cols, data}), optional `dist` (list, OpenCV order), optional `image_size`
/// ([width, height] px, the size K was calibrated at), `T_ee_cam` (4x4 nested list or 16 values,
/// metres) and optional `residuals` (free-form, not read). Any other key is refused with its line
/// and the closest valid key (a misspelt `distortion:` must not import without distortion).
/// `T_ee_cam` may be absent only when `require_T_ee_cam` is false (calibrate_camera's output,
/// before hand-eye calibration). Throws DataError naming the file and field.
Calibration read_calibration_yaml(const std::string& path, bool require_T_ee_cam = true);

/// Image files (png, jpg, jpeg, bmp, tif) in a folder, sorted by name. Throws if none.
std::vector<std::string> list_images(const std::string& dir);

}  // namespace lapfov::data
