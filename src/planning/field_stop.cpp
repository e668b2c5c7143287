#include "lapfov/planning/field_stop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace lapfov::planning {

void FieldStopOptions::validate() const {
  if (dark_threshold < 0 || dark_threshold > 254)
    throw std::invalid_argument("field stop: dark_threshold must be in [0, 254]");
  if (!(min_boundary_frac > 0.0) || min_boundary_frac > 1.0)
    throw std::invalid_argument("field stop: min_boundary_frac must be in (0, 1]");
  if (!(max_rms_frac > 0.0)) throw std::invalid_argument("field stop: max_rms_frac must be > 0");
  if (!(min_radius_frac > 0.0) || !(max_radius_frac > min_radius_frac))
    throw std::invalid_argument("field stop: need 0 < min_radius_frac < max_radius_frac");
}

namespace {

struct Circle {
  cv::Point2d c;
  double r = 0.0;
};

// Kasa's algebraic fit: least squares of x^2 + y^2 + D x + E y + F = 0.
bool fit_circle(const std::vector<cv::Point2d>& pts, Circle& out) {
  if (pts.size() < 3) return false;
  cv::Matx33d A = cv::Matx33d::zeros();
  cv::Vec3d b(0, 0, 0);
  for (const auto& p : pts) {
    const cv::Vec3d row(p.x, p.y, 1.0);
    const double rhs = -(p.x * p.x + p.y * p.y);
    for (int i = 0; i < 3; ++i) {
      b[i] += row[i] * rhs;
      for (int j = 0; j < 3; ++j) A(i, j) += row[i] * row[j];
    }
  }
  cv::Vec3d s;
  if (!cv::solve(A, b, s, cv::DECOMP_SVD)) return false;
  out.c = {-s[0] / 2.0, -s[1] / 2.0};
  const double r2 = out.c.x * out.c.x + out.c.y * out.c.y - s[2];
  if (!(r2 > 0.0)) return false;
  out.r = std::sqrt(r2);
  return true;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

void check_field_stop_frames(int frames, bool distal) {
  if (frames < 0 || frames > kMaxFieldStopFrames)
    throw std::invalid_argument("--field-stop must be in [0, " +
                                std::to_string(kMaxFieldStopFrames) + "] frames");
  if (frames > 0 && !distal)
    throw std::invalid_argument(
        "--field-stop is for --tip-mode distal (--field-stop 0 with another tip mode)");
}

void FieldStopFitter::add(const cv::Mat& f) {
  if (f.type() != CV_8UC3 || (frames_ > 0 && f.size() != brightest_.size()))
    throw std::invalid_argument("detect_field_stop: frames must be CV_8UC3 of one size");
  std::vector<cv::Mat> ch;
  cv::split(f, ch);
  const cv::Mat b = cv::max(ch[0], cv::max(ch[1], ch[2]));
  brightest_ = frames_ == 0 ? b : cv::max(brightest_, b);
  ++frames_;
}

void FieldStopFitter::clear() {
  brightest_.release();
  frames_ = 0;
}

std::optional<FieldStop> detect_field_stop(const std::vector<cv::Mat>& frames,
                                           const FieldStopOptions& opt) {
  opt.validate();
  FieldStopFitter fitter;
  for (const auto& f : frames) fitter.add(f);
  return fitter.fit(opt);
}

std::optional<FieldStop> FieldStopFitter::fit(const FieldStopOptions& opt) const {
  opt.validate();
  if (frames_ == 0) throw std::invalid_argument("detect_field_stop: no frame");
  const cv::Mat& brightest = brightest_;
  const cv::Size size = brightest.size();
  cv::Mat bright = brightest > opt.dark_threshold;
  cv::medianBlur(bright, bright, 5);  // specks of noise in the vignette, dark specular holes
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(bright, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return std::nullopt;
  const auto& outline = *std::max_element(
      contours.begin(), contours.end(),
      [](const auto& a, const auto& b) { return cv::contourArea(a) < cv::contourArea(b); });
  std::vector<cv::Point2d> pts;
  const int margin = 3;  // boundary this near the image border is the border, not the stop
  for (const auto& p : outline)
    if (p.x >= margin && p.y >= margin && p.x < size.width - margin && p.y < size.height - margin)
      pts.emplace_back(p.x, p.y);
  const double diag = std::hypot(size.width, size.height);
  Circle c;
  if (!fit_circle(pts, c)) return std::nullopt;
  // Robust refit: dark tissue touching the vignette dents the outline inwards locally.
  std::vector<cv::Point2d> in = pts;
  for (int it = 0; it < 4; ++it) {
    std::vector<double> res;
    res.reserve(pts.size());
    for (const auto& p : pts) res.push_back(std::abs(std::hypot(p.x - c.c.x, p.y - c.c.y) - c.r));
    const double band = std::max(2.0, 3.0 * 1.4826 * median(res));
    in.clear();
    for (size_t k = 0; k < pts.size(); ++k)
      if (res[k] <= band) in.push_back(pts[k]);
    if (!fit_circle(in, c)) return std::nullopt;
  }
  double ss = 0.0;
  for (const auto& p : in) ss += std::pow(std::hypot(p.x - c.c.x, p.y - c.c.y) - c.r, 2);
  FieldStop stop;
  stop.centre_px = c.c;
  stop.radius_px = c.r;
  stop.rms_px = std::sqrt(ss / static_cast<double>(in.size()));
  stop.inliers = static_cast<int>(in.size());
  stop.boundary_points = static_cast<int>(pts.size());
  const double circumference = 2.0 * M_PI * c.r;
  if (stop.inliers < opt.min_boundary_frac * circumference) return std::nullopt;
  if (stop.rms_px > opt.max_rms_frac * diag) return std::nullopt;
  const double half_short = 0.5 * std::min(size.width, size.height);
  if (c.r < opt.min_radius_frac * half_short || c.r > opt.max_radius_frac * half_short)
    return std::nullopt;
  return stop;
}

double distance_to_view_edge(const cv::Point2d& p, const cv::Size& image,
                             const std::optional<FieldStop>& stop) {
  double d = std::min({p.x, p.y, image.width - 1 - p.x, image.height - 1 - p.y});
  if (stop)
    d = std::min(d, stop->radius_px - std::hypot(p.x - stop->centre_px.x, p.y - stop->centre_px.y));
  return std::max(0.0, d);
}

}  // namespace lapfov::planning
