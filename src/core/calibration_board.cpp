#include "lapfov/core/calibration_board.hpp"

#include <algorithm>
#include <cstdio>

#include "lapfov/core/enum_names.hpp"

namespace lapfov::core {

std::vector<Eigen::Vector3d> CalibrationBoard::corner_points() const {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<size_t>(std::max(0, corner_count())));
  for (int j = 0; j < corners_y(); ++j)
    for (int i = 0; i < corners_x(); ++i)
      pts.emplace_back((i + 1) * square_m, (j + 1) * square_m, 0.0);
  return pts;
}

std::string CalibrationBoard::check() const {
  if (squares_x < 3 || squares_y < 3) return "a board needs at least 3x3 squares";
  if (!(square_m > 0)) return "the square side must be positive";
  if (kind == BoardKind::kChessboard && (squares_x + squares_y) % 2 == 0)
    return "a chessboard needs an odd squares_x + squares_y (e.g. 9x6), or its corner order is "
           "ambiguous under a half turn";
  if (kind == BoardKind::kCharuco && !(marker_m > 0 && marker_m < square_m))
    return "ChArUco markers must be smaller than the squares";
  if (kind == BoardKind::kCharuco && (aruco_dictionary < 0 || aruco_dictionary > 20))
    return "unknown ArUco dictionary " + std::to_string(aruco_dictionary);
  return {};
}

std::string CalibrationBoard::describe() const {
  char buf[160];
  if (kind == BoardKind::kCharuco)
    std::snprintf(buf, sizeof buf, "%s %dx%d squares of %.1f mm, %.1f mm markers (dictionary %d)",
                  enum_name(kind, kBoardKindNames), squares_x, squares_y, square_m * 1e3,
                  marker_m * 1e3, aruco_dictionary);
  else
    std::snprintf(buf, sizeof buf, "%s %dx%d squares of %.1f mm", enum_name(kind, kBoardKindNames),
                  squares_x, squares_y, square_m * 1e3);
  return buf;
}

}  // namespace lapfov::core
