// Camera and hand-eye calibration against the board renderer's exact ground truth: the rendered
// corners where the camera model puts them, K within 0.5 %, T_ee_cam within 1 mm and 0.2 deg
// with logged-pose noise of 0.1 mm / 0.05 deg, for a chessboard and a ChArUco board; every
// refusal (too few, repeated, fronto-parallel or clustered views; pure translation, one rotation
// axis) fed on purpose; the calibration YAML read back by read_calibration_yaml.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <opencv2/aruco/charuco.hpp>

#include "common/scratch.hpp"
#include "lapfov/core/enum_names.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/calibration.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/sim/board_scene.hpp"
#include "lapfov/sim/scenario.hpp"

namespace core = lapfov::core;
namespace data = lapfov::data;
namespace sim = lapfov::sim;

namespace {

core::PinholeCamera test_camera(bool distorted) {
  core::PinholeCamera cam = core::PinholeCamera::from_hfov(640, 480, 60.0 * M_PI / 180.0);
  cam.fy = 1.002 * cam.fx;
  cam.cx += 6.0;
  cam.cy -= 4.0;
  if (distorted) cam.dist = {-0.12, 0.03, 0.0005, -0.0003, 0.0};
  return cam;
}

core::CalibrationBoard test_board(core::BoardKind kind) {
  core::CalibrationBoard b;
  b.kind = kind;
  return b;
}

struct Rendered {
  std::vector<data::BoardView> views;
  std::vector<Eigen::Matrix4d> T_cam_board;  // of the views kept
  std::vector<Eigen::Matrix4d> T_base_ee;    // exact, of the views kept
  sim::BoardRig rig;
};

Rendered render_views(const core::CalibrationBoard& board, const core::PinholeCamera& cam, int n,
                      std::uint64_t seed) {
  sim::BoardRenderOptions ro;
  ro.camera = cam;
  sim::BoardRenderer r(board, ro);
  Rendered out;
  out.rig = sim::make_board_rig(board, cam, sim::default_T_ee_cam(), n, {}, seed);
  cv::Mat rgb;
  for (int i = 0; i < n; ++i) {
    r.render(out.rig.T_cam_board[i], seed * 100 + i + 1, rgb);
    data::BoardView v;
    if (!data::detect_board(rgb, board, v)) continue;
    v.name = "view " + std::to_string(i);
    out.views.push_back(v);
    out.T_cam_board.push_back(out.rig.T_cam_board[i]);
    out.T_base_ee.push_back(out.rig.T_base_ee[i]);
  }
  return out;
}

double rel_err_max(const core::PinholeCamera& a, const core::PinholeCamera& t) {
  return std::max({std::abs(a.fx / t.fx - 1), std::abs(a.fy / t.fy - 1), std::abs(a.cx / t.cx - 1),
                   std::abs(a.cy / t.cy - 1)});
}

std::string tmp_path(const std::string& name) {
  return (lapfov::testing::process_temp_dir() / ("lapfov_calib_" + name)).string();
}

// Camera calibration, then hand-eye on the same views with noisy logged poses.
void check_board_calibration(core::BoardKind kind) {
  const auto board = test_board(kind);
  const auto cam = test_camera(true);
  const Rendered r = render_views(board, cam, 18, 11);
  ASSERT_GE(r.views.size(), 16u) << "the board should be found in nearly every rendered view";
  const auto cal = data::calibrate_camera(r.views, {cam.width, cam.height}, board);
  const double ek = rel_err_max(cal.camera, cam);
  std::printf("%s: %zu views, RMS %.4f px, worst K error %.4f%%, k1 %.5f (true %.5f)\n",
              core::enum_name(kind, core::kBoardKindNames), r.views.size(), cal.rms_px, 100 * ek,
              cal.camera.dist[0], cam.dist[0]);
  EXPECT_LT(ek, 0.005);
  EXPECT_LT(cal.rms_px, 0.2);
  EXPECT_NEAR(cal.camera.dist[0], cam.dist[0], 0.01);
  ASSERT_EQ(cal.per_view_rms_px.size(), r.views.size());
  // The board poses the calibration found are the rendered ones.
  for (size_t i = 0; i < r.views.size(); ++i) {
    const Eigen::Matrix4d d = core::inverse(r.T_cam_board[i]) * cal.T_cam_board[i];
    EXPECT_LT((d.topRightCorner<3, 1>().norm()), 2e-3) << r.views[i].name;
    EXPECT_LT(core::rotation_angle(d.topLeftCorner<3, 3>()), 0.3 * M_PI / 180) << r.views[i].name;
  }

  std::mt19937_64 rng(5);
  std::vector<Eigen::Matrix4d> logged;
  for (const auto& T : r.T_base_ee)
    logged.push_back(sim::perturb_pose(T, 1e-4, 0.05 * M_PI / 180.0, rng));
  const auto he = data::calibrate_hand_eye(r.views, logged, cal.camera);
  ASSERT_EQ(he.methods.size(), 5u);
  const Eigen::Matrix4d& truth = r.rig.T_ee_cam;
  for (const auto& m : he.methods) {
    ASSERT_TRUE(m.ok) << core::enum_name(m.method, data::kHandEyeMethodNames) << ": " << m.error;
    const Eigen::Matrix4d d = core::inverse(truth) * m.T_ee_cam;
    const double rot_deg = core::rotation_angle(d.topLeftCorner<3, 3>()) * 180 / M_PI;
    const double trans_mm =
        (m.T_ee_cam.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm() * 1e3;
    std::printf(
        "  %-10s reprojection %.3f px, rotation error %.4f deg, translation error %.3f mm\n",
        core::enum_name(m.method, data::kHandEyeMethodNames), m.rms_px, rot_deg, trans_mm);
    EXPECT_LT(rot_deg, 0.2) << core::enum_name(m.method, data::kHandEyeMethodNames);
    EXPECT_LT(trans_mm, 1.0) << core::enum_name(m.method, data::kHandEyeMethodNames);
    // The board's pose in base is recovered too.
    const Eigen::Matrix4d db = core::inverse(r.rig.T_base_board) * m.T_base_board;
    EXPECT_LT((db.topRightCorner<3, 1>().norm()), 2e-3);
  }
  EXPECT_GE(he.best, 0);
  for (const auto& m : he.methods) EXPECT_LE(he.best_result().rms_px, m.rms_px);
}

}  // namespace

TEST(CalibrationBoard, CornerIdsAreOpenCvCharucoIds) {
  const auto board = test_board(core::BoardKind::kCharuco);
  const auto cb = cv::aruco::CharucoBoard::create(
      board.squares_x, board.squares_y, static_cast<float>(board.square_m),
      static_cast<float>(board.marker_m), cv::aruco::getPredefinedDictionary(0));
  const auto pts = board.corner_points();
  ASSERT_EQ(pts.size(), cb->chessboardCorners.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(pts[i].x(), cb->chessboardCorners[i].x, 1e-7);
    EXPECT_NEAR(pts[i].y(), cb->chessboardCorners[i].y, 1e-7);
  }
}

TEST(CalibrationBoard, RefusesUnusableBoards) {
  core::CalibrationBoard b;
  b.squares_x = 8;  // 8 + 6 even: a half turn maps the corners onto themselves
  EXPECT_FALSE(b.check().empty());
  EXPECT_THROW(sim::BoardRenderer(b, {}), std::invalid_argument);
  data::BoardView v;
  EXPECT_THROW(data::detect_board(cv::Mat(10, 10, CV_8UC3), b, v), data::DataError);
  b = test_board(core::BoardKind::kCharuco);
  b.marker_m = b.square_m;
  EXPECT_FALSE(b.check().empty());
}

// The renderer puts every corner where PinholeCamera::project (K + distortion) says, as found by
// the detector, in the id order the board defines.
TEST(BoardRenderer, CornersLandWhereTheCameraModelProjectsThem) {
  for (auto kind : {core::BoardKind::kChessboard, core::BoardKind::kCharuco}) {
    const auto board = test_board(kind);
    const auto cam = test_camera(true);
    sim::BoardRenderOptions ro;
    ro.camera = cam;
    sim::BoardRenderer r(board, ro);
    const auto poses = sim::board_view_poses(board, cam, 4, {}, 3);
    double worst = 0.0, ss = 0.0;
    int n = 0;
    cv::Mat rgb;
    for (const auto& T : poses) {
      r.render(T, 1, rgb);
      ASSERT_EQ(rgb.type(), CV_8UC3);
      data::BoardView v;
      ASSERT_TRUE(data::detect_board(rgb, board, v))
          << core::enum_name(kind, core::kBoardKindNames);
      const auto truth = r.corner_pixels(T);
      for (size_t k = 0; k < v.ids.size(); ++k) {
        const double e =
            (truth[v.ids[k]] - Eigen::Vector2d(v.image_points[k].x, v.image_points[k].y)).norm();
        worst = std::max(worst, e);
        ss += e * e;
        ++n;
      }
    }
    std::printf("%s: %d corners, RMS %.4f px, worst %.4f px from the projected truth\n",
                core::enum_name(kind, core::kBoardKindNames), n, std::sqrt(ss / n), worst);
    EXPECT_LT(std::sqrt(ss / n), 0.1);
    EXPECT_LT(worst, 0.5);
  }
}

TEST(BoardRenderer, DeterministicForASeed) {
  const auto board = test_board(core::BoardKind::kChessboard);
  sim::BoardRenderOptions ro;
  ro.camera = test_camera(false);
  sim::BoardRenderer r(board, ro);
  const auto T = sim::board_view_poses(board, ro.camera, 1, {}, 9)[0];
  cv::Mat a, b, c;
  r.render(T, 4, a);
  r.render(T, 4, b);
  r.render(T, 5, c);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
}

TEST(Calibration, ChessboardKAndHandEyeAgainstGroundTruth) {
  check_board_calibration(core::BoardKind::kChessboard);
}

TEST(Calibration, CharucoKAndHandEyeAgainstGroundTruth) {
  check_board_calibration(core::BoardKind::kCharuco);
}

TEST(Calibration, RefusesTooFewRepeatedFlatOrClusteredViews) {
  const auto board = test_board(core::BoardKind::kChessboard);
  const auto cam = test_camera(false);
  const cv::Size size(cam.width, cam.height);
  const Rendered r = render_views(board, cam, 10, 21);
  ASSERT_GE(r.views.size(), 9u);
  auto expect_refusal = [&](const std::vector<data::BoardView>& views, const std::string& what) {
    try {
      data::calibrate_camera(views, size, board);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const data::DataError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
  };
  expect_refusal({r.views.begin(), r.views.begin() + 5}, "too few views");
  // One view repeated (sub-pixel jitter) is one view.
  std::vector<data::BoardView> same(9, r.views[0]);
  for (size_t i = 0; i < same.size(); ++i)
    for (auto& p : same[i].image_points) p.x += 0.1f * i;
  expect_refusal(same, "too few distinct views");
  // Fronto-parallel: the board's image is a similarity of the board in every view.
  std::vector<data::BoardView> flat;
  for (int i = 0; i < 9; ++i) {
    data::BoardView v = r.views[0];
    const double a = 0.05 * i, s = 2000.0 + 50 * i, x0 = 20.0 + 25 * i, y0 = 20.0 + 18 * i;
    for (size_t k = 0; k < v.object_points.size(); ++k) {
      const double x = v.object_points[k].x, y = v.object_points[k].y;
      v.image_points[k] =
          cv::Point2f(static_cast<float>(x0 + s * (std::cos(a) * x - std::sin(a) * y)),
                      static_cast<float>(y0 + s * (std::sin(a) * x + std::cos(a) * y)));
    }
    flat.push_back(v);
  }
  expect_refusal(flat, "orientation varies by only");
  // Every corner squeezed into one corner of the image.
  std::vector<data::BoardView> small = r.views;
  for (auto& v : small)
    for (auto& p : v.image_points) p = cv::Point2f(p.x * 0.3f, p.y * 0.3f);
  expect_refusal(small, "cover");
  // Good views pass.
  EXPECT_NO_THROW(data::calibrate_camera(r.views, size, board));
}

TEST(HandEye, RefusesDegenerateMotion) {
  std::vector<Eigen::Matrix4d> T;
  const Eigen::Matrix4d T0 = core::make_transform(core::exp_so3({0.3, -0.2, 0.1}), {0.4, 0, 0.3});
  data::HandEyeOptions o;
  auto refusal = [&](const std::string& what) {
    try {
      data::check_hand_eye_motion(T, o, nullptr, nullptr);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const data::DataError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  for (int i = 0; i < 3; ++i) T.push_back(T0);
  refusal("too few pose-logged views");
  T.clear();
  for (int i = 0; i < 8; ++i)  // pure translation
    T.push_back(T0 * core::make_transform(core::Mat3::Identity(), {0.01 * i, 0.02 * (i % 3), 0}));
  refusal("pure translation");
  T.clear();
  for (int i = 0; i < 8; ++i)  // rotations about one axis (the flange's z), any translation
    T.push_back(T0 * core::make_transform(core::exp_so3({0, 0, 0.15 * i}), {0.01 * i, 0, 0}));
  refusal("about one axis");
  T.clear();
  for (int i = 0; i < 8; ++i)
    T.push_back(T0 * core::make_transform(core::exp_so3({0.1 * (i % 3), 0.12 * (i % 2), 0.05 * i}),
                                          {0.01 * i, 0, 0}));
  double rot = 0, spread = 0;
  EXPECT_NO_THROW(data::check_hand_eye_motion(T, o, &rot, &spread));
  EXPECT_GT(rot, o.min_rotation_rad);
  EXPECT_GT(spread, o.min_axis_spread_rad);
  // Views and poses must pair up.
  EXPECT_THROW(data::calibrate_hand_eye(std::vector<data::BoardView>(3), T, test_camera(false)),
               data::DataError);
}

// The YAML the tools write is the one read_calibration_yaml reads (residuals and all), with and
// without T_ee_cam.
TEST(CalibrationYaml, WrittenFilesReadBack) {
  const auto board = test_board(core::BoardKind::kChessboard);
  const auto cam = test_camera(true);
  const Rendered r = render_views(board, cam, 10, 31);
  const auto cal = data::calibrate_camera(r.views, {cam.width, cam.height}, board);
  const std::string cam_path = tmp_path("camera.yaml"), full_path = tmp_path("calib.yaml");
  data::write_calibration_yaml(cam_path, {cal.camera, std::nullopt, &cal, nullptr, {}});
  EXPECT_THROW(data::read_calibration_yaml(cam_path), data::DataError);  // no T_ee_cam
  const auto c = data::read_calibration_yaml(cam_path, false);
  EXPECT_FALSE(c.has_T_ee_cam);
  EXPECT_EQ(c.image_width, cam.width);
  EXPECT_EQ(c.image_height, cam.height);
  EXPECT_LT((c.K - cal.camera.K()).norm(), 1e-6);
  ASSERT_EQ(c.dist.size(), 5u);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(c.dist[k], cal.camera.dist[k], 1e-9);

  std::mt19937_64 rng(1);
  std::vector<Eigen::Matrix4d> logged;
  for (const auto& T : r.T_base_ee) logged.push_back(sim::perturb_pose(T, 1e-4, 1e-3, rng));
  const auto he = data::calibrate_hand_eye(r.views, logged, cal.camera);
  data::write_calibration_yaml(full_path,
                               {cal.camera, he.best_result().T_ee_cam, nullptr, &he, cam_path});
  const auto f = data::read_calibration_yaml(full_path);
  EXPECT_TRUE(f.has_T_ee_cam);
  EXPECT_LT((f.T_ee_cam - he.best_result().T_ee_cam).norm(), 1e-9);
  // The camera residuals were carried over from the camera file.
  std::ifstream in(full_path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("per_view_rms_px"), std::string::npos);
  EXPECT_NE(text.find("distortion_model"), std::string::npos);
  EXPECT_NE(text.find("daniilidis"), std::string::npos);
  std::filesystem::remove(cam_path);
  std::filesystem::remove(full_path);
}
