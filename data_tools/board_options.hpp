#pragma once
// The calibration-board flags shared by calibrate_camera, calibrate_hand_eye and synth_board.
#include <string>

#include <CLI/CLI.hpp>

#include "lapfov/app/option_rows.hpp"
#include "lapfov/core/calibration_board.hpp"
#include "lapfov/core/enum_names.hpp"

namespace lapfov::tools {

struct BoardArgs {
  std::string kind = "chessboard";
  core::CalibrationBoard board;
};

inline void add_board_options(CLI::App& app, BoardArgs& a) {
  lapfov::app::add_option_rows(
      app, {{"--board", &a.kind, "board type: chessboard | charuco"},
            {"--squares-x", &a.board.squares_x, "squares along the board's x axis"},
            {"--squares-y", &a.board.squares_y, "squares along the board's y axis"},
            {"--square", &a.board.square_m, "side of one square [m]"},
            {"--marker", &a.board.marker_m, "ChArUco: side of one marker [m]"},
            {"--dictionary", &a.board.aruco_dictionary,
             "ChArUco: OpenCV ArUco dictionary id (0 = DICT_4X4_50, 4 = DICT_5X5_50)"}});
}

/// The board the flags describe; std::invalid_argument (exit 2) for an unusable one.
inline core::CalibrationBoard board_from(const BoardArgs& a) {
  core::CalibrationBoard b = a.board;
  b.kind = core::enum_parse<core::BoardKind>(a.kind, core::kBoardKindNames, "--board");
  const std::string why = b.check();
  if (!why.empty()) throw std::invalid_argument("--board: " + why);
  return b;
}

}  // namespace lapfov::tools
