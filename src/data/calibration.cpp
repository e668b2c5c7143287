#include "lapfov/data/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <stdexcept>

#include <yaml-cpp/yaml.h>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/core/enum_names.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/frame_source.hpp"

namespace lapfov::data {

namespace {

constexpr double kDeg = 180.0 / M_PI;

std::string fmt(const char* f, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

void check_board(const core::CalibrationBoard& board) {
  const std::string why = board.check();
  if (!why.empty()) throw DataError("calibration board: " + why);
}

cv::Mat to_grey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat g;
  cv::cvtColor(image, g, image.channels() == 4 ? cv::COLOR_RGBA2GRAY : cv::COLOR_RGB2GRAY);
  return g;
}

// Mean grey level at the centre of the quad of corners a, b, c, d (a 3x3 patch).
double quad_centre_level(const cv::Mat& grey, const cv::Point2f& a, const cv::Point2f& b,
                         const cv::Point2f& c, const cv::Point2f& d) {
  const cv::Point2f m = 0.25f * (a + b + c + d);
  const int x = std::clamp(static_cast<int>(std::lround(m.x)), 1, grey.cols - 2);
  const int y = std::clamp(static_cast<int>(std::lround(m.y)), 1, grey.rows - 2);
  return cv::mean(grey(cv::Rect(x - 1, y - 1, 3, 3)))[0];
}

bool detect_chessboard(const cv::Mat& grey, const core::CalibrationBoard& board,
                       std::vector<cv::Point2f>& pts, std::vector<int>& ids) {
  const int nx = board.corners_x(), ny = board.corners_y();
  // The classic detector with sub-pixel refinement (milliseconds), the sector-based one
  // (slower, more robust to blur and glare) where it fails.
  const cv::Size pattern(nx, ny);
  if (cv::findChessboardCorners(grey, pattern, pts,
                                cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    double spacing = std::numeric_limits<double>::infinity();
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i)
        spacing =
            std::min(spacing, static_cast<double>(cv::norm(pts[j * nx + i + 1] - pts[j * nx + i])));
    const int win = std::clamp(static_cast<int>(0.3 * spacing), 2, 11);
    cv::cornerSubPix(grey, pts, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 60, 1e-4));
  } else if (!cv::findChessboardCornersSB(grey, pattern, pts, cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return false;
  }
  if (static_cast<int>(pts.size()) != nx * ny) return false;
  // Same handedness as the board frame (x to y turns the way it does in the image, y down).
  const cv::Point2f ex = pts[1] - pts[0], ey = pts[nx] - pts[0];
  if (ex.x * ey.y - ex.y * ey.x < 0) {
    std::vector<cv::Point2f> f(pts.size());
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) f[j * nx + i] = pts[(ny - 1 - j) * nx + i];
    pts.swap(f);
  }
  // Square (1, 1) is black and (2, 1) white; otherwise the detector started from the far end.
  const double s11 = quad_centre_level(grey, pts[0], pts[1], pts[nx], pts[nx + 1]);
  const double s21 = quad_centre_level(grey, pts[1], pts[2], pts[nx + 1], pts[nx + 2]);
  if (s11 > s21) std::reverse(pts.begin(), pts.end());
  ids.resize(pts.size());
  for (size_t k = 0; k < ids.size(); ++k) ids[k] = static_cast<int>(k);
  return true;
}

bool detect_charuco(const cv::Mat& grey, const core::CalibrationBoard& board, int min_corners,
                    std::vector<cv::Point2f>& pts, std::vector<int>& ids) {
  const auto dict = cv::aruco::getPredefinedDictionary(board.aruco_dictionary);
  const auto cb = cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y,
                                                  static_cast<float>(board.square_m),
                                                  static_cast<float>(board.marker_m), dict);
  std::vector<std::vector<cv::Point2f>> mc;
  std::vector<int> mid;
  cv::aruco::detectMarkers(grey, dict, mc, mid);
  if (mid.size() < 2) return false;
  cv::Mat c, i;
  cv::aruco::interpolateCornersCharuco(mc, mid, grey, cb, c, i);
  if (i.total() < static_cast<size_t>(std::max(4, min_corners))) return false;
  pts.assign(c.begin<cv::Point2f>(), c.end<cv::Point2f>());
  ids.assign(i.begin<int>(), i.end<int>());
  // Sub-pixel refinement over a window sized to the white gap between a corner and the markers
  // next to it (OpenCV's own window is a fixed 5 px; one that reaches a marker edge biases).
  double marker_px = 0.0;
  for (const auto& q : mc) marker_px += cv::norm(q[1] - q[0]) + cv::norm(q[2] - q[1]);
  marker_px /= 2.0 * mc.size();
  const double gap_px = 0.5 * marker_px * (board.square_m - board.marker_m) / board.marker_m;
  const int win = std::clamp(static_cast<int>(0.8 * gap_px), 2, 11);
  cv::cornerSubPix(grey, pts, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 60, 1e-4));
  return true;
}

cv::Mat K_of(const core::PinholeCamera& cam) {
  cv::Mat K;
  cv::eigen2cv(cam.K(), K);
  return K;
}

cv::Mat dist_of(const core::PinholeCamera& cam) {
  return cv::Mat(1, 5, CV_64F, const_cast<double*>(cam.dist.data())).clone();
}

Eigen::Matrix4d pose_of(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(tvec.reshape(1, 3), te);
  return core::make_transform(Re, te);
}

// Board normal in the camera frame from the view's homography under a nominal camera (focal
// max(W, H), centred): only used to tell whether the board's orientation varies between views,
// for which the exact focal does not matter.
Eigen::Vector3d nominal_normal(const BoardView& v, cv::Size size) {
  std::vector<cv::Point2f> xy;
  for (const auto& p : v.object_points) xy.emplace_back(p.x, p.y);
  const cv::Mat H = cv::findHomography(xy, v.image_points, 0);
  if (H.empty()) return Eigen::Vector3d::Zero();
  Eigen::Matrix3d He;
  cv::cv2eigen(H, He);
  const double f = std::max(size.width, size.height);
  Eigen::Matrix3d K0;
  K0 << f, 0, 0.5 * (size.width - 1), 0, f, 0.5 * (size.height - 1), 0, 0, 1;
  const Eigen::Matrix3d M = K0.inverse() * He;
  return M.col(0).normalized().cross(M.col(1).normalized()).normalized();
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b, bool unsigned_axis) {
  double c = a.normalized().dot(b.normalized());
  if (unsigned_axis) c = std::abs(c);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

std::vector<cv::Point3f> board_points_cv(const core::CalibrationBoard& board,
                                         const std::vector<int>& ids) {
  const auto all = board.corner_points();
  std::vector<cv::Point3f> out;
  for (int id : ids)
    out.emplace_back(static_cast<float>(all[id].x()), static_cast<float>(all[id].y()), 0.f);
  return out;
}

}  // namespace

bool detect_board(const cv::Mat& image, const core::CalibrationBoard& board, BoardView& out,
                  int min_charuco_corners) {
  check_board(board);
  if (image.empty()) return false;
  const cv::Mat grey = to_grey(image);
  out.image_points.clear();
  out.ids.clear();
  const bool found =
      board.kind == core::BoardKind::kCharuco
          ? detect_charuco(grey, board, min_charuco_corners, out.image_points, out.ids)
          : detect_chessboard(grey, board, out.image_points, out.ids);
  out.object_points = found ? board_points_cv(board, out.ids) : std::vector<cv::Point3f>{};
  return found;
}

CollectedViews collect_board_views(FrameSource& src, const core::CalibrationBoard& board,
                                   const CollectOptions& o, std::ostream* log) {
  check_board(board);
  const int every = o.every, max_views = o.max_views;
  if (every < 1) throw DataError("collect_board_views: every must be >= 1");
  if (!src.recorded() && max_views <= 0 && o.max_frames <= 0)
    throw DataError(src.describe() + ": a live source needs a limit (views or frames)");
  CollectedViews c;
  c.image_size = src.frame_size();
  long total = src.frame_count();
  if (o.max_frames > 0) total = total > 0 ? std::min(total, o.max_frames) : o.max_frames;
  std::unique_ptr<core::Progress> prog;
  if (log)
    prog =
        std::make_unique<core::Progress>(total > 0 ? total : 0, "board detection", "frames", *log);
  bool all_posed = true;
  SourceFrame f;
  const auto failed = [&](long k) {
    if (src.recorded()) return false;  // the end of a recording
    throw DataError(src.describe() + ": no frame after " + std::to_string(k) + " (disconnected?)");
  };
  for (long k = 0;; ++k) {
    if (max_views > 0 && static_cast<int>(c.views.size()) >= max_views) break;
    if (o.max_frames > 0 && k >= o.max_frames) break;
    if (k % every != 0) {
      if (!src.skip() && !failed(k)) break;
      if (prog) prog->advance();
      continue;
    }
    if (!src.grab({}, f) && !failed(k)) break;
    ++c.frames_read;
    if (prog) prog->advance(1, std::to_string(c.views.size()) + " views");
    if (f.rgb.size() != c.image_size)
      throw DataError(src.describe() + ": frame " + std::to_string(f.index) + " is " +
                      std::to_string(f.rgb.cols) + "x" + std::to_string(f.rgb.rows) +
                      ", the first was " + std::to_string(c.image_size.width) + "x" +
                      std::to_string(c.image_size.height));
    BoardView v;
    if (!detect_board(f.rgb, board, v)) continue;
    v.name = "frame " + std::to_string(f.index);
    c.views.push_back(std::move(v));
    c.frame_index.push_back(f.index);
    all_posed = all_posed && f.has_pose;
    c.T_base_ee.push_back(f.T_base_ee);
  }
  if (prog) prog->finish(std::to_string(c.views.size()) + " views");
  if (!all_posed) c.T_base_ee.clear();
  return c;
}

double board_coverage(const std::vector<BoardView>& views, cv::Size size, int cx, int cy) {
  if (cx < 1 || cy < 1 || size.width < 1 || size.height < 1) return 0.0;
  std::vector<char> hit(static_cast<size_t>(cx * cy), 0);
  for (const auto& v : views)
    for (const auto& p : v.image_points) {
      const int i = std::clamp(static_cast<int>(p.x * cx / size.width), 0, cx - 1);
      const int j = std::clamp(static_cast<int>(p.y * cy / size.height), 0, cy - 1);
      hit[j * cx + i] = 1;
    }
  return static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / (cx * cy);
}

double reprojection_rms(const BoardView& v, const core::PinholeCamera& cam,
                        const Eigen::Matrix4d& T_cam_board) {
  if (v.object_points.empty()) return 0.0;
  double ss = 0.0;
  for (size_t k = 0; k < v.object_points.size(); ++k) {
    const auto& o = v.object_points[k];
    const auto uv = cam.project(core::transform_point(T_cam_board, Eigen::Vector3d(o.x, o.y, o.z)));
    if (!uv) return std::numeric_limits<double>::infinity();
    ss += (*uv - Eigen::Vector2d(v.image_points[k].x, v.image_points[k].y)).squaredNorm();
  }
  return std::sqrt(ss / v.object_points.size());
}

Eigen::Matrix4d board_pose(const BoardView& v, const core::PinholeCamera& cam, double* rms_px) {
  if (v.object_points.size() < 4) throw DataError(v.name + ": fewer than 4 board corners");
  cv::Mat rvec, tvec;
  const cv::Mat K = K_of(cam), D = dist_of(cam);
  if (!cv::solvePnP(v.object_points, v.image_points, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE))
    throw DataError(v.name + ": no board pose found (solvePnP)");
  cv::solvePnPRefineLM(v.object_points, v.image_points, K, D, rvec, tvec);
  const Eigen::Matrix4d T = pose_of(rvec, tvec);
  if (rms_px) *rms_px = reprojection_rms(v, cam, T);
  return T;
}

CameraCalibration calibrate_camera(const std::vector<BoardView>& views, cv::Size size,
                                   const core::CalibrationBoard& board,
                                   const CameraCalibrationOptions& o) {
  check_board(board);
  const int n = static_cast<int>(views.size());
  const std::string need = ", need at least " + std::to_string(o.min_views);
  if (n < o.min_views)
    throw DataError("too few views: the board was found in " + std::to_string(n) + need);
  // Distinct views: a view whose corners all lie within duplicate_px of a kept view's repeats it.
  std::vector<const BoardView*> kept;
  for (const auto& v : views) {
    bool dup = false;
    for (const BoardView* k : kept) {
      if (k->ids != v.ids) continue;
      double dmax = 0.0;
      for (size_t i = 0; i < v.image_points.size(); ++i)
        dmax =
            std::max(dmax, static_cast<double>(cv::norm(v.image_points[i] - k->image_points[i])));
      if (dmax < o.duplicate_px) {
        dup = true;
        break;
      }
    }
    if (!dup) kept.push_back(&v);
  }
  if (static_cast<int>(kept.size()) < o.min_views)
    throw DataError("too few distinct views: " + std::to_string(kept.size()) + " of " +
                    std::to_string(n) + " (the others repeat a view within " +
                    fmt("%.1f", o.duplicate_px) + " px)" + need);
  CameraCalibration r;
  r.board = board.describe();
  r.distortion = o.distortion;
  r.coverage = board_coverage(views, size, o.coverage_cells_x, o.coverage_cells_y);
  if (r.coverage < o.min_coverage)
    throw DataError("degenerate views: the board corners cover " + fmt("%.0f%%", 100 * r.coverage) +
                    " of the image's " + std::to_string(o.coverage_cells_x) + "x" +
                    std::to_string(o.coverage_cells_y) + " cells, need " +
                    fmt("%.0f%%", 100 * o.min_coverage) + " (move the board towards the edges)");
  std::vector<Eigen::Vector3d> normals;
  for (const BoardView* v : kept) normals.push_back(nominal_normal(*v, size));
  for (size_t i = 0; i < normals.size(); ++i)
    for (size_t j = i + 1; j < normals.size(); ++j)
      r.tilt_spread_rad = std::max(r.tilt_spread_rad, angle_between(normals[i], normals[j], false));
  if (r.tilt_spread_rad < o.min_tilt_spread_rad)
    throw DataError("degenerate views: the board's orientation varies by only " +
                    fmt("%.1f", r.tilt_spread_rad * kDeg) + " deg across the views, need " +
                    fmt("%.0f", o.min_tilt_spread_rad * kDeg) +
                    " (fronto-parallel or one pose: tilt the board)");

  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  for (const auto& v : views) {
    if (v.object_points.size() != v.image_points.size() || v.object_points.size() < 4)
      throw DataError(v.name + ": a view needs at least 4 corners with board positions");
    obj.push_back(v.object_points);
    img.push_back(v.image_points);
  }
  int flags = 0;
  switch (o.distortion) {
    case DistortionModel::kNone:
      flags = cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
      r.dist_terms = 0;
      break;
    case DistortionModel::kK1K2:
      flags = cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
      r.dist_terms = 2;
      break;
    case DistortionModel::kK1K2P1P2:
      flags = cv::CALIB_FIX_K3;
      r.dist_terms = 4;
      break;
    case DistortionModel::kK1K2P1P2K3:
      r.dist_terms = 5;
      break;
  }
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    r.rms_px = cv::calibrateCamera(
        obj, img, size, K, D, rvecs, tvecs, flags,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  } catch (const cv::Exception& e) {
    throw DataError(std::string("calibration failed: ") + e.err);
  }
  Eigen::Matrix3d Ke;
  cv::cv2eigen(K, Ke);
  if (!Ke.allFinite() || !(Ke(0, 0) > 0) || !(Ke(1, 1) > 0) || !std::isfinite(r.rms_px))
    throw DataError("calibration failed: no finite camera model fits the views");
  r.camera = core::PinholeCamera::from_K(Ke, size.width, size.height);
  for (int k = 0; k < 5 && k < static_cast<int>(D.total()); ++k) r.camera.dist[k] = D.at<double>(k);
  for (size_t i = 0; i < views.size(); ++i) {
    r.T_cam_board.push_back(pose_of(rvecs[i], tvecs[i]));
    r.per_view_rms_px.push_back(reprojection_rms(views[i], r.camera, r.T_cam_board.back()));
    r.view_names.push_back(views[i].name);
  }
  return r;
}

void check_hand_eye_motion(const std::vector<Eigen::Matrix4d>& T, const HandEyeOptions& o,
                           double* max_rotation_rad, double* axis_spread_rad) {
  const int n = static_cast<int>(T.size());
  if (n < std::max(3, o.min_views))
    throw DataError("too few pose-logged views: " + std::to_string(n) + ", need at least " +
                    std::to_string(std::max(3, o.min_views)));
  double max_rot = 0.0, spread = 0.0;
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d R = T[i].topLeftCorner<3, 3>().transpose() * T[j].topLeftCorner<3, 3>();
      const Eigen::Vector3d w = core::log_so3(R);
      max_rot = std::max(max_rot, w.norm());
      if (w.norm() >= o.min_rotation_rad) axes.push_back(w.normalized());
    }
  for (size_t i = 0; i < axes.size(); ++i)
    for (size_t j = i + 1; j < axes.size(); ++j)
      spread = std::max(spread, angle_between(axes[i], axes[j], true));
  if (max_rotation_rad) *max_rotation_rad = max_rot;
  if (axis_spread_rad) *axis_spread_rad = spread;
  if (max_rot < o.min_rotation_rad)
    throw DataError("degenerate motion: the flange turns by at most " +
                    fmt("%.2f", max_rot * kDeg) + " deg between views (pure translation), need " +
                    fmt("%.0f", o.min_rotation_rad * kDeg) + " deg about two different axes");
  if (spread < o.min_axis_spread_rad)
    throw DataError("degenerate motion: every rotation between views is about one axis (axes " +
                    fmt("%.1f", spread * kDeg) + " deg apart, need " +
                    fmt("%.0f", o.min_axis_spread_rad * kDeg) +
                    "): hand-eye needs rotations about two non-parallel axes");
}

HandEyeCalibration calibrate_hand_eye(const std::vector<BoardView>& views,
                                      const std::vector<Eigen::Matrix4d>& T_base_ee,
                                      const core::PinholeCamera& camera, const HandEyeOptions& o) {
  if (views.size() != T_base_ee.size())
    throw DataError("hand-eye: " + std::to_string(views.size()) + " board views but " +
                    std::to_string(T_base_ee.size()) + " flange poses");
  HandEyeCalibration r;
  check_hand_eye_motion(T_base_ee, o, &r.max_rotation_rad, &r.axis_spread_rad);
  std::vector<Eigen::Matrix4d> T_cam_board;
  std::vector<cv::Mat> Rg, tg, Rt, tt;
  for (size_t i = 0; i < views.size(); ++i) {
    T_cam_board.push_back(board_pose(views[i], camera));
    r.view_names.push_back(views[i].name);
    cv::Mat a, b, c, d;
    cv::eigen2cv(Eigen::Matrix3d(T_base_ee[i].topLeftCorner<3, 3>()), a);
    cv::eigen2cv(Eigen::Vector3d(T_base_ee[i].topRightCorner<3, 1>()), b);
    cv::eigen2cv(Eigen::Matrix3d(T_cam_board[i].topLeftCorner<3, 3>()), c);
    cv::eigen2cv(Eigen::Vector3d(T_cam_board[i].topRightCorner<3, 1>()), d);
    Rg.push_back(a), tg.push_back(b), Rt.push_back(c), tt.push_back(d);
  }
  double best = std::numeric_limits<double>::infinity();
  for (int m = 0; m < 5; ++m) {
    HandEyeMethodResult res;
    res.method = static_cast<HandEyeMethod>(m);
    cv::Mat R, t;
    try {
      cv::calibrateHandEye(Rg, tg, Rt, tt, R, t, static_cast<cv::HandEyeCalibrationMethod>(m));
      Eigen::Matrix3d Re;
      Eigen::Vector3d te;
      cv::cv2eigen(R, Re);
      cv::cv2eigen(t.reshape(1, 3), te);
      res.T_ee_cam = core::make_transform(Re, te);
      std::string why;
      if (!core::is_rigid(res.T_ee_cam, 1e-6, &why)) throw std::runtime_error("not rigid: " + why);
      // The board's pose in base through every view; its mean predicts each view.
      Eigen::Matrix3d Rsum = Eigen::Matrix3d::Zero();
      Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < views.size(); ++i) {
        const Eigen::Matrix4d Tb = T_base_ee[i] * res.T_ee_cam * T_cam_board[i];
        Rsum += Tb.topLeftCorner<3, 3>();
        tsum += Tb.topRightCorner<3, 1>();
      }
      res.T_base_board = core::make_transform(core::orthonormalize(Rsum), tsum / views.size());
      const Eigen::Matrix4d T_cam_ee = core::inverse(res.T_ee_cam);
      double ss = 0.0;
      size_t npts = 0;
      for (size_t i = 0; i < views.size(); ++i) {
        const Eigen::Matrix4d pred = T_cam_ee * core::inverse(T_base_ee[i]) * res.T_base_board;
        const double e = reprojection_rms(views[i], camera, pred);
        res.per_view_rms_px.push_back(e);
        ss += e * e * views[i].object_points.size();
        npts += views[i].object_points.size();
      }
      res.rms_px = std::sqrt(ss / std::max<size_t>(1, npts));
      res.ok = std::isfinite(res.rms_px);
      if (!res.ok) res.error = "board behind the camera for some view";
    } catch (const std::exception& e) {
      res.ok = false;
      res.error = e.what();
    }
    if (res.ok && res.rms_px < best) best = res.rms_px, r.best = m;
    r.methods.push_back(res);
  }
  if (r.best < 0) throw DataError("hand-eye: every method failed (" + r.methods[0].error + ")");
  return r;
}

namespace {
void emit_rows(YAML::Emitter& out, const Eigen::MatrixXd& M) {
  out << YAML::BeginSeq;
  for (int i = 0; i < M.rows(); ++i) {
    out << YAML::Flow << YAML::BeginSeq;
    for (int j = 0; j < M.cols(); ++j) out << M(i, j);
    out << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}
void emit_list(YAML::Emitter& out, const std::vector<double>& v) {
  out << YAML::Flow << YAML::BeginSeq;
  for (double x : v) out << x;
  out << YAML::EndSeq;
}
}  // namespace

void write_calibration_yaml(const std::string& path, const CalibrationRecord& rec) {
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::Comment(
      "lapfov calibration (SPEC 3): K [px], dist (OpenCV order k1 k2 p1 p2 k3), "
      "image_size [w, h] px, T_ee_cam [m]");
  out << YAML::BeginMap;
  out << YAML::Key << "K" << YAML::Value;
  emit_rows(out, rec.camera.K());
  out << YAML::Key << "dist" << YAML::Value;
  emit_list(out, std::vector<double>(rec.camera.dist.begin(), rec.camera.dist.end()));
  out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq
      << rec.camera.width << rec.camera.height << YAML::EndSeq;
  if (rec.T_ee_cam) {
    out << YAML::Key << "T_ee_cam" << YAML::Value;
    emit_rows(out, *rec.T_ee_cam);
  }
  // The residuals of the calibrations that made the file (read_calibration_yaml skips them).
  YAML::Node carried;
  bool has_carried = false;
  if (!rec.camera_calibration && !rec.camera_calibration_from.empty()) {
    try {
      const YAML::Node src = YAML::LoadFile(rec.camera_calibration_from);
      if (src["residuals"] && src["residuals"]["camera"]) {
        carried = src["residuals"]["camera"];
        has_carried = true;
      }
    } catch (const YAML::Exception& e) {
      throw DataError(rec.camera_calibration_from + ": invalid YAML: " + e.what());
    }
  }
  if (rec.camera_calibration || rec.hand_eye || has_carried) {
    out << YAML::Key << "residuals" << YAML::Value << YAML::BeginMap;
    if (const CameraCalibration* c = rec.camera_calibration) {
      out << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "board" << YAML::Value << c->board;
      out << YAML::Key << "distortion_model" << YAML::Value
          << core::enum_name(c->distortion, kDistortionModelNames);
      out << YAML::Key << "views" << YAML::Value << c->per_view_rms_px.size();
      out << YAML::Key << "rms_px" << YAML::Value << c->rms_px;
      out << YAML::Key << "coverage" << YAML::Value << c->coverage;
      out << YAML::Key << "tilt_spread_deg" << YAML::Value << c->tilt_spread_rad * kDeg;
      out << YAML::Key << "per_view_rms_px" << YAML::Value;
      emit_list(out, c->per_view_rms_px);
      out << YAML::Key << "view_names" << YAML::Value << YAML::Flow << c->view_names;
      out << YAML::EndMap;
    } else if (has_carried) {
      out << YAML::Key << "camera" << YAML::Value << carried;
    }
    if (const HandEyeCalibration* h = rec.hand_eye) {
      const auto& b = h->best_result();
      out << YAML::Key << "hand_eye" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "method" << YAML::Value << core::enum_name(b.method, kHandEyeMethodNames);
      out << YAML::Key << "views" << YAML::Value << b.per_view_rms_px.size();
      out << YAML::Key << "rms_px" << YAML::Value << b.rms_px;
      out << YAML::Key << "max_rotation_deg" << YAML::Value << h->max_rotation_rad * kDeg;
      out << YAML::Key << "axis_spread_deg" << YAML::Value << h->axis_spread_rad * kDeg;
      out << YAML::Key << "per_view_rms_px" << YAML::Value;
      emit_list(out, b.per_view_rms_px);
      out << YAML::Key << "view_names" << YAML::Value << YAML::Flow << h->view_names;
      out << YAML::Key << "methods" << YAML::Value << YAML::BeginMap;
      for (const auto& m : h->methods) {
        out << YAML::Key << core::enum_name(m.method, kHandEyeMethodNames) << YAML::Value
            << YAML::Flow << YAML::BeginMap;
        if (m.ok)
          out << YAML::Key << "rms_px" << YAML::Value << m.rms_px;
        else
          out << YAML::Key << "error" << YAML::Value << m.error;
        out << YAML::EndMap;
      }
      out << YAML::EndMap << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot write calibration file");
  f << out.c_str() << "\n";
  if (!f) throw std::runtime_error(path + ": write failed");
}

cv::Mat calibration_figure(const std::vector<BoardView>& views, cv::Size size,
                           const std::vector<double>& err, double rms_px, const std::string& title,
                           int cells_x, int cells_y) {
  const int panel_h = 420, top = 40, pad = 30;
  const double s = static_cast<double>(panel_h) / std::max(1, size.height);
  const int pw = std::max(1, static_cast<int>(size.width * s));
  const int bw = 520;
  cv::Mat fig(top + panel_h + 2 * pad, pad + pw + 2 * pad + bw + pad, CV_8UC3,
              cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(fig, title, {pad, 26}, font, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  // Coverage: cells holding a corner shaded, every view's corners in its own colour.
  const cv::Point o(pad, top + pad);
  std::vector<char> hit(static_cast<size_t>(std::max(1, cells_x * cells_y)), 0);
  for (const auto& v : views)
    for (const auto& p : v.image_points) {
      const int i = std::clamp(static_cast<int>(p.x * cells_x / size.width), 0, cells_x - 1);
      const int j = std::clamp(static_cast<int>(p.y * cells_y / size.height), 0, cells_y - 1);
      hit[j * cells_x + i] = 1;
    }
  for (int j = 0; j < cells_y; ++j)
    for (int i = 0; i < cells_x; ++i) {
      const cv::Rect cell(o.x + pw * i / cells_x, o.y + panel_h * j / cells_y, pw / cells_x,
                          panel_h / cells_y);
      if (hit[j * cells_x + i]) cv::rectangle(fig, cell, {225, 240, 225}, cv::FILLED);
      cv::rectangle(fig, cell, {200, 200, 200}, 1);
    }
  for (size_t k = 0; k < views.size(); ++k) {
    cv::Mat hsv(
        1, 1, CV_8UC3,
        cv::Scalar(static_cast<int>(170.0 * k / std::max<size_t>(1, views.size())), 220, 200)),
        bgr;
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
    for (const auto& p : views[k].image_points)
      cv::circle(fig, o + cv::Point(static_cast<int>(p.x * s), static_cast<int>(p.y * s)), 2,
                 {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])},
                 cv::FILLED, cv::LINE_AA);
  }
  cv::rectangle(fig, cv::Rect(o.x, o.y, pw, panel_h), {0, 0, 0}, 1);
  cv::putText(fig,
              "corner coverage " +
                  fmt("%.0f%%", 100 * board_coverage(views, size, cells_x, cells_y)) + " (" +
                  std::to_string(size.width) + "x" + std::to_string(size.height) + " px)",
              {o.x, o.y + panel_h + 20}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  // Per-view RMS reprojection error bars.
  const cv::Point b0(o.x + pw + 2 * pad + 40, o.y);
  const int bh = panel_h, bww = bw - 40;
  double ymax = rms_px;
  for (double e : err) ymax = std::max(ymax, std::isfinite(e) ? e : 0.0);
  ymax = ymax > 0 ? 1.15 * ymax : 1.0;
  cv::rectangle(fig, cv::Rect(b0.x, b0.y, bww, bh), {0, 0, 0}, 1);
  for (int t = 0; t <= 4; ++t) {
    const int y = b0.y + bh - bh * t / 4;
    cv::line(fig, {b0.x - 4, y}, {b0.x, y}, {0, 0, 0}, 1);
    cv::putText(fig, fmt("%.3g", ymax * t / 4), {b0.x - 40, y + 4}, font, 0.35, {0, 0, 0}, 1,
                cv::LINE_AA);
  }
  const int n = static_cast<int>(err.size());
  for (int k = 0; k < n; ++k) {
    const double e = std::isfinite(err[k]) ? err[k] : ymax;
    const int x0 = b0.x + bww * k / std::max(1, n) + 1,
              x1 = b0.x + bww * (k + 1) / std::max(1, n) - 1;
    const int y = b0.y + bh - static_cast<int>(bh * e / ymax);
    cv::rectangle(fig, cv::Point(x0, y), cv::Point(std::max(x0, x1), b0.y + bh), {190, 120, 40},
                  cv::FILLED);
  }
  const int yr = b0.y + bh - static_cast<int>(bh * rms_px / ymax);
  cv::line(fig, {b0.x, yr}, {b0.x + bww, yr}, {40, 40, 220}, 1, cv::LINE_AA);
  cv::putText(fig, "per-view RMS reprojection error [px]; red: overall " + fmt("%.3f", rms_px),
              {b0.x, b0.y + bh + 20}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  return fig;
}

}  // namespace lapfov::data
