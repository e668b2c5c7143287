#include "lapfov/sim/board_scene.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/core/se3.hpp"

namespace lapfov::sim {

namespace {

// Reflectance texture of the board: (x, y) on the board [m] maps to texture pixel coordinate
// (x * ppm + margin, y * ppm + margin), pixel k covering [k, k + 1).
cv::Mat make_texture(const core::CalibrationBoard& b, const BoardRenderOptions& o, double ppm,
                     double margin_px) {
  const int pps = o.texture_px_per_square;
  const int W = static_cast<int>(std::lround(b.squares_x * pps + 2 * margin_px));
  const int H = static_cast<int>(std::lround(b.squares_y * pps + 2 * margin_px));
  cv::Mat tex(H, W, CV_32F, cv::Scalar(o.white));
  const int m = static_cast<int>(std::lround(margin_px));
  std::vector<char> black(static_cast<size_t>(b.squares_x * b.squares_y), 0);
  if (b.kind == core::BoardKind::kChessboard) {
    for (int j = 0; j < b.squares_y; ++j)
      for (int i = 0; i < b.squares_x; ++i) black[j * b.squares_x + i] = (i + j) % 2 == 0;
  } else {
    // The squares without a marker are the black ones; markers are OpenCV's own drawings,
    // warped onto the corners OpenCV's board model gives them (so detection agrees with it).
    const auto dict = cv::aruco::getPredefinedDictionary(b.aruco_dictionary);
    const auto board =
        cv::aruco::CharucoBoard::create(b.squares_x, b.squares_y, static_cast<float>(b.square_m),
                                        static_cast<float>(b.marker_m), dict);
    std::fill(black.begin(), black.end(), 1);
    for (size_t k = 0; k < board->objPoints.size(); ++k) {
      const auto& c = board->objPoints[k];
      const cv::Point3f ctr = 0.25f * (c[0] + c[1] + c[2] + c[3]);
      const int si = static_cast<int>(std::floor(ctr.x / b.square_m));
      const int sj = static_cast<int>(std::floor(ctr.y / b.square_m));
      if (si >= 0 && sj >= 0 && si < b.squares_x && sj < b.squares_y)
        black[sj * b.squares_x + si] = 0;
    }
    for (int j = 0; j < b.squares_y; ++j)
      for (int i = 0; i < b.squares_x; ++i)
        if (black[j * b.squares_x + i])
          tex(cv::Rect(m + i * pps, m + j * pps, pps, pps)).setTo(o.black);
    const int bits = dict->markerSize + 2;
    const int cell = std::max(1, static_cast<int>(b.marker_m * ppm) / bits);
    for (size_t k = 0; k < board->objPoints.size(); ++k) {
      cv::Mat marker;
      cv::aruco::drawMarker(dict, board->ids[k], bits * cell, marker, 1);
      const float n = static_cast<float>(marker.cols);
      // Pixel-centre coordinates on both sides: a pixel's centre is at its integer index.
      const cv::Point2f src[4] = {
          {-0.5f, -0.5f}, {n - 0.5f, -0.5f}, {n - 0.5f, n - 0.5f}, {-0.5f, n - 0.5f}};
      cv::Point2f dst[4];
      for (int q = 0; q < 4; ++q)
        dst[q] = cv::Point2f(static_cast<float>(board->objPoints[k][q].x * ppm + margin_px - 0.5),
                             static_cast<float>(board->objPoints[k][q].y * ppm + margin_px - 0.5));
      cv::Mat mf;
      marker.convertTo(mf, CV_32F, (o.white - o.black) / 255.0, o.black);
      cv::Mat mask(marker.size(), CV_8U, cv::Scalar(255)), warped, wmask;
      const cv::Mat M = cv::getPerspectiveTransform(src, dst);
      cv::warpPerspective(mf, warped, M, tex.size(), cv::INTER_NEAREST);
      cv::warpPerspective(mask, wmask, M, tex.size(), cv::INTER_NEAREST);
      warped.copyTo(tex, wmask);
    }
    return tex;
  }
  for (int j = 0; j < b.squares_y; ++j)
    for (int i = 0; i < b.squares_x; ++i)
      if (black[j * b.squares_x + i])
        tex(cv::Rect(m + i * pps, m + j * pps, pps, pps)).setTo(o.black);
  (void)ppm;
  return tex;
}

}  // namespace

BoardRenderer::BoardRenderer(const core::CalibrationBoard& board, const BoardRenderOptions& options)
    : board_(board), options_(options) {
  const std::string why = board.check();
  if (!why.empty()) throw std::invalid_argument("calibration board: " + why);
  if (options.supersample < 1 || options.texture_px_per_square < 8)
    throw std::invalid_argument("board renderer: supersample >= 1, texture_px_per_square >= 8");
  px_per_m_ = options.texture_px_per_square / board.square_m;
  margin_px_ = std::round(options.margin_squares * options.texture_px_per_square);
  texture_ = make_texture(board, options, px_per_m_, margin_px_);
  // One undistorted ray per sample, computed once (undistortion iterates).
  const auto& cam = options.camera;
  const int S = options.supersample, W = cam.width, H = cam.height;
  rays_.resize(static_cast<size_t>(W) * H * S * S);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rr) {
    for (int y = rr.start; y < rr.end; ++y)
      for (int x = 0; x < W; ++x)
        for (int a = 0; a < S; ++a)
          for (int c = 0; c < S; ++c) {
            // Stratified samples around the pixel centre (integer pixel coordinates, as K maps).
            const double u = x + (c + 0.5) / S - 0.5, v = y + (a + 0.5) / S - 0.5;
            const Eigen::Vector2d xn =
                cam.undistort({(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy});
            rays_[((static_cast<size_t>(y) * W + x) * S + a) * S + c] =
                cv::Vec2f(static_cast<float>(xn.x()), static_cast<float>(xn.y()));
          }
  });
}

double BoardRenderer::reflectance(double bx, double by) const {
  // Bilinear over the texture, pixel centres at k + 0.5.
  const double tx = bx * px_per_m_ + margin_px_ - 0.5, ty = by * px_per_m_ + margin_px_ - 0.5;
  if (tx < 0 || ty < 0 || tx > texture_.cols - 1 || ty > texture_.rows - 1)
    return options_.background;
  const int ix = std::min(static_cast<int>(tx), texture_.cols - 2);
  const int iy = std::min(static_cast<int>(ty), texture_.rows - 2);
  const double ax = tx - ix, ay = ty - iy;
  const float* r0 = texture_.ptr<float>(iy);
  const float* r1 = texture_.ptr<float>(iy + 1);
  return (r0[ix] * (1 - ax) + r0[ix + 1] * ax) * (1 - ay) +
         (r1[ix] * (1 - ax) + r1[ix + 1] * ax) * ay;
}

void BoardRenderer::render(const Eigen::Matrix4d& T_cam_board, std::uint64_t noise_seed,
                           cv::Mat& rgb) const {
  const auto& cam = options_.camera;
  const int S = options_.supersample, W = cam.width, H = cam.height;
  const Eigen::Matrix3d R = T_cam_board.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T_cam_board.topRightCorner<3, 1>();
  const Eigen::Vector3d n = R.col(2);
  const double nt = n.dot(t);
  cv::Mat lin(H, W, CV_32F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rr) {
    for (int y = rr.start; y < rr.end; ++y) {
      float* out = lin.ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        double acc = 0.0;
        for (int k = 0; k < S * S; ++k) {
          const cv::Vec2f& xn = rays_[(static_cast<size_t>(y) * W + x) * S * S + k];
          const Eigen::Vector3d d(xn[0], xn[1], 1.0);
          const double dn = d.dot(n);
          double value = options_.background;
          if (std::abs(dn) > 1e-12) {
            const double s = nt / dn;  // ray parameter: z-depth of the hit
            if (s > 0) {
              const Eigen::Vector3d b = R.transpose() * (s * d - t);
              const double cosang = std::abs(dn) / d.norm();
              value = reflectance(b.x(), b.y()) *
                      (options_.ambient + (1.0 - options_.ambient) * cosang);
            }
          }
          acc += value;
        }
        out[x] = static_cast<float>(acc / (S * S));
      }
    }
  });
  if (options_.blur_sigma_px > 0)
    cv::GaussianBlur(lin, lin, cv::Size(0, 0), options_.blur_sigma_px);
  if (options_.noise_std > 0) {
    cv::Mat noise(H, W, CV_32F);
    cv::RNG rng(noise_seed ? noise_seed : 1);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.noise_std);
    lin += noise;
  }
  cv::Mat grey;
  lin.convertTo(grey, CV_8U, 255.0);
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
}

std::vector<Eigen::Vector2d> BoardRenderer::corner_pixels(
    const Eigen::Matrix4d& T_cam_board) const {
  std::vector<Eigen::Vector2d> px;
  for (const auto& p : board_.corner_points()) {
    const auto uv = options_.camera.project(core::transform_point(T_cam_board, p));
    px.push_back(uv ? *uv : Eigen::Vector2d::Constant(std::nan("")));
  }
  return px;
}

std::vector<Eigen::Matrix4d> board_view_poses(const core::CalibrationBoard& board,
                                              const core::PinholeCamera& camera, int n,
                                              const BoardViewOptions& o, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d centre(0.5 * board.width_m(), 0.5 * board.height_m(), 0.0);
  const auto pts = board.corner_points();
  std::vector<Eigen::Matrix4d> out;
  int tries = 0;
  while (static_cast<int>(out.size()) < n) {
    if (++tries > 2000 * std::max(1, n))
      throw std::runtime_error("board_view_poses: the camera cannot see the whole board at " +
                               std::to_string(o.distance_min_m) + "-" +
                               std::to_string(o.distance_max_m) + " m");
    // Viewing direction (board frame, towards the board: +z) tilted off the normal.
    const double tilt = o.tilt_min_rad + (o.tilt_max_rad - o.tilt_min_rad) * u(rng);
    const double az = 2 * M_PI * u(rng);
    const Eigen::Vector3d view(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az),
                               std::cos(tilt));
    const double dist = o.distance_min_m + (o.distance_max_m - o.distance_min_m) * u(rng);
    const Eigen::Vector3d C = centre - dist * view;
    const Eigen::Vector3d look =
        centre + Eigen::Vector3d(o.look_offset * board.width_m() * (2 * u(rng) - 1),
                                 o.look_offset * board.height_m() * (2 * u(rng) - 1), 0.0);
    const double roll = o.roll_max_rad * (2 * u(rng) - 1);
    const Eigen::Vector3d x_hint(std::cos(roll), std::sin(roll), 0.0);
    const Eigen::Matrix3d R_board_cam = core::rotation_from_z_and_x_hint(look - C, x_hint);
    const Eigen::Matrix4d T_cam_board = core::inverse(core::make_transform(R_board_cam, C));
    bool ok = true;
    for (const auto& p : pts) {
      const auto uv = camera.project(core::transform_point(T_cam_board, p));
      if (!uv || !camera.in_image(*uv, o.margin_px)) {
        ok = false;
        break;
      }
    }
    if (ok) out.push_back(T_cam_board);
  }
  return out;
}

BoardRig make_board_rig(const core::CalibrationBoard& board, const core::PinholeCamera& camera,
                        const Eigen::Matrix4d& T_ee_cam, int n, const BoardViewOptions& options,
                        std::uint64_t seed) {
  BoardRig rig;
  // The board lies on the table in front of the arm, printed face up (board z down).
  rig.T_base_board = core::make_transform(
      core::exp_so3(Eigen::Vector3d(M_PI, 0, 0)) * core::exp_so3(Eigen::Vector3d(0, 0, 0.3)),
      Eigen::Vector3d(0.45, -0.05, -0.30));
  rig.T_ee_cam = T_ee_cam;
  rig.T_cam_board = board_view_poses(board, camera, n, options, seed);
  const Eigen::Matrix4d T_cam_ee = core::inverse(T_ee_cam);
  for (const auto& T_cb : rig.T_cam_board)
    rig.T_base_ee.push_back(rig.T_base_board * core::inverse(T_cb) * T_cam_ee);
  return rig;
}

Eigen::Matrix4d perturb_pose(const Eigen::Matrix4d& T, double sigma_m, double sigma_rad,
                             std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  core::Vec6 xi;
  for (int k = 0; k < 3; ++k) xi(k) = sigma_m * g(rng);
  for (int k = 3; k < 6; ++k) xi(k) = sigma_rad * g(rng);
  return T * core::exp_se3(xi);
}

}  // namespace lapfov::sim
