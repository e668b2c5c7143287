#pragma once
// A planar calibration target, shared by the renderer that draws it (sim) and the detector that
// finds it (data): a chessboard, or a ChArUco board (OpenCV contrib aruco).
//
// Board frame (OpenCV's): origin at the outer corner of square (0, 0), x along the squares_x
// columns, y along the squares_y rows, z = x cross y, pointing away from the printed face. The
// inner corners are the calibration points, numbered row-major (x fastest) from 0: corner
// (i, j), i < squares_x - 1, j < squares_y - 1, sits at ((i + 1) s, (j + 1) s, 0) with s the
// square side; for ChArUco these numbers are OpenCV's charuco ids.
//
//   lapfov::core::CalibrationBoard b;               // 9 x 6 chessboard, 20 mm squares
//   b.kind = lapfov::core::BoardKind::kCharuco;      // or ChArUco with 15 mm markers
//   const auto pts = b.corner_points();             // 8 x 5 = 40 points [m]
#include <string>
#include <vector>

#include <Eigen/Core>

namespace lapfov::core {

enum class BoardKind { kChessboard = 0, kCharuco = 1 };
inline constexpr const char* kBoardKindNames[] = {"chessboard", "charuco"};

struct CalibrationBoard {
  BoardKind kind = BoardKind::kChessboard;
  int squares_x = 9;        ///< squares along x (a chessboard needs squares_x + squares_y odd)
  int squares_y = 6;        ///< squares along y
  double square_m = 0.02;   ///< side of one square [m]
  double marker_m = 0.015;  ///< ChArUco: side of one marker [m], < square_m
  /// ChArUco: OpenCV's predefined dictionary id (cv::aruco::PREDEFINED_DICTIONARY_NAME;
  /// 0 = DICT_4X4_50, 4 = DICT_5X5_50, 8 = DICT_6X6_50).
  int aruco_dictionary = 0;

  int corners_x() const { return squares_x - 1; }
  int corners_y() const { return squares_y - 1; }
  int corner_count() const { return corners_x() * corners_y(); }
  double width_m() const { return squares_x * square_m; }
  double height_m() const { return squares_y * square_m; }
  /// Board-frame position of every inner corner, in id order [m].
  std::vector<Eigen::Vector3d> corner_points() const;
  /// Empty when the board is usable, otherwise why not (sizes, marker fit, chessboard parity).
  std::string check() const;
  /// "chessboard 9x6 squares of 20.0 mm" / "charuco 9x6 squares of 20.0 mm, 15.0 mm markers".
  std::string describe() const;
};

}  // namespace lapfov::core
