#include "lapfov/planning/view_generator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace lapfov::planning {

namespace {
constexpr int kBuckets = 1024;

bool in_open_unit(double q) {
  return q > 0.0 && q < 1.0;
}
}  // namespace

void ViewGeneratorOptions::validate() const {
  if (!(w1 > 0.0) || !std::isfinite(w1))
    throw std::invalid_argument("view generator: w1 must be > 0");
  if (!(w2 <= 0.0) || !std::isfinite(w2))
    throw std::invalid_argument("view generator: w2 must be <= 0 (it weighs a moving cost)");
  if (!in_open_unit(quantile))
    throw std::invalid_argument("view generator: quantile must be in (0,1)");
  if (!in_open_unit(region_quantile))
    throw std::invalid_argument("view generator: region_quantile must be in (0,1)");
  if (!(hysteresis_diag >= 0.0) || hysteresis_diag > 1.0)
    throw std::invalid_argument("view generator: hysteresis_diag must be in [0,1]");
  if (!(arrive_diag >= 0.0) || arrive_diag > 1.0)
    throw std::invalid_argument("view generator: arrive_diag must be in [0,1]");
}

float quantile_by_sort(std::vector<float>& values, double q) {
  if (values.empty()) throw std::invalid_argument("quantile of an empty set");
  std::sort(values.begin(), values.end());
  const double pos = q * (values.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(values.size() - 1, lo + 1);
  return static_cast<float>(values[lo] + (pos - lo) * (values[hi] - values[lo]));
}

TargetResult reference_target(const cv::Mat& dm, const cv::Point2f& tip_px,
                              const ViewGeneratorOptions& opt) {
  CV_Assert(dm.type() == CV_32FC1);
  const float diag = static_cast<float>(std::hypot(dm.cols, dm.rows));
  const float scale = static_cast<float>(opt.normalise_distance ? opt.w2 / diag : opt.w2);
  std::vector<float> r(dm.total());
  for (int y = 0; y < dm.rows; ++y)
    for (int x = 0; x < dm.cols; ++x)
      r[static_cast<size_t>(y) * dm.cols + x] =
          static_cast<float>(opt.w1) * dm.at<float>(y, x) +
          scale * std::sqrt((x - tip_px.x) * (x - tip_px.x) + (y - tip_px.y) * (y - tip_px.y));
  std::vector<float> sorted = r;
  TargetResult out;
  out.reward_quantile = quantile_by_sort(sorted, opt.quantile);
  for (int pass = 0; pass < 2 && out.num_candidates == 0; ++pass) {
    float best = std::numeric_limits<float>::infinity();
    for (int y = 0; y < dm.rows; ++y)
      for (int x = 0; x < dm.cols; ++x) {
        const float ri = r[static_cast<size_t>(y) * dm.cols + x];
        const bool cand = pass == 0 ? ri > out.reward_quantile : ri >= out.reward_quantile;
        if (!cand) continue;
        ++out.num_candidates;
        const float d2 = (x - tip_px.x) * (x - tip_px.x) + (y - tip_px.y) * (y - tip_px.y);
        if (d2 < best) {
          best = d2;
          out.target_px = {x, y};
          out.reward = ri;
        }
      }
  }
  return out;
}

ViewGenerator::ViewGenerator(const cv::Mat& heatmap, cv::Size image_size,
                             const ViewGeneratorOptions& opt)
    : opt_(opt), size_(image_size) {
  opt_.validate();
  if (heatmap.empty() || heatmap.channels() != 1 || heatmap.dims != 2)
    throw std::invalid_argument("heatmap must be a non-empty single-channel 2-D map");
  if (heatmap.rows < 2 || heatmap.cols < 2)
    throw std::invalid_argument("heatmap of size " + std::to_string(heatmap.cols) + "x" +
                                std::to_string(heatmap.rows) + " is too small (need >= 2x2)");
  if (heatmap.depth() != CV_32F && heatmap.depth() != CV_64F)
    throw std::invalid_argument("heatmap must be float32 or float64");
  if (image_size.width < 2 || image_size.height < 2)
    throw std::invalid_argument("camera image size must be at least 2x2");
  cv::Mat hm;
  heatmap.convertTo(hm, CV_32F);
  if (!cv::checkRange(hm, true))
    throw std::invalid_argument("heatmap contains NaN or infinite values");
  double minv = 0.0, maxv = 0.0;
  cv::minMaxLoc(hm, &minv, &maxv);
  if (minv < 0.0) throw std::invalid_argument("heatmap has negative values");
  if (!(maxv > 0.0)) throw std::invalid_argument("heatmap is zero everywhere");
  // Once, at start-up: the heatmap lives in normalised image coordinates, so any camera size works.
  cv::resize(hm, dm_, size_, 0, 0, hm.cols > size_.width ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::max(dm_, 0.0, dm_);
  cv::minMaxLoc(dm_, nullptr, &maxv);
  dm_ /= maxv;

  const size_t n = dm_.total();
  w1dm_.resize(n);
  r_.resize(n);
  bucket_buf_.resize(n);
  bucket_.resize(n);
  cand_.resize(n);
  bucket_count_.resize(kBuckets);
  for (int y = 0; y < dm_.rows; ++y)
    for (int x = 0; x < dm_.cols; ++x)
      w1dm_[static_cast<size_t>(y) * dm_.cols + x] =
          static_cast<float>(opt_.w1) * dm_.at<float>(y, x);

  // Preferred region (criterion 1) and the distance to it.
  std::vector<float> dm_values(dm_.begin<float>(), dm_.end<float>());
  region_level_ = quantile_by_sort(dm_values, opt_.region_quantile);
  cv::Mat outside = dm_ < region_level_;  // 255 outside, 0 inside
  if (cv::countNonZero(outside) == static_cast<int>(n)) outside = dm_ < 1.0f;
  cv::distanceTransform(outside, region_dist_px_, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);

  const float diag = static_cast<float>(std::hypot(size_.width, size_.height));
  dist_scale_ = static_cast<float>(opt_.normalise_distance ? opt_.w2 / diag : opt_.w2);
  hysteresis_px_ = static_cast<float>(opt_.hysteresis_diag * diag);
  arrive_px_ = static_cast<float>(opt_.arrive_diag * diag);
}

float ViewGenerator::distance_to_region(const cv::Point2f& px) const noexcept {
  const float cx = std::clamp(px.x, 0.0f, static_cast<float>(size_.width - 1));
  const float cy = std::clamp(px.y, 0.0f, static_cast<float>(size_.height - 1));
  const int ix = static_cast<int>(std::lround(cx)), iy = static_cast<int>(std::lround(cy));
  // Outside the image: add the way back in.
  return region_dist_px_.at<float>(iy, ix) + std::hypot(px.x - cx, px.y - cy);
}

void ViewGenerator::reset() noexcept {
  holding_ = have_target_ = have_anchor_ = false;
}

TargetResult ViewGenerator::compute_target(const cv::Point2f& tip_px) noexcept {
  const int w = size_.width, h = size_.height;
  const size_t n = r_.size();
  // Bucket range from bounds, not the exact range, so rewards and buckets come out of one pass:
  // DM is in [0, 1] and the farthest pixel is a corner.
  float far2 = 0.0f;
  for (const cv::Point2f c :
       {cv::Point2f(0, 0), cv::Point2f(w - 1, 0), cv::Point2f(0, h - 1), cv::Point2f(w - 1, h - 1)})
    far2 =
        std::max(far2, (c.x - tip_px.x) * (c.x - tip_px.x) + (c.y - tip_px.y) * (c.y - tip_px.y));
  const float rlo = dist_scale_ * std::sqrt(far2) * 1.0001f - 1e-6f;
  const float rhi = static_cast<float>(opt_.w1) * 1.0001f + 1e-6f;
  const float inv = (kBuckets - 1) / (rhi - rlo);
  // Pass 1: rewards (Eq. r) and their bucket (monotone in r, so order statistics stay in theirs).
  for (int y = 0; y < h; ++y) {
    const float dy2 = (y - tip_px.y) * (y - tip_px.y);
    const float* a = &w1dm_[static_cast<size_t>(y) * w];
    float* r = &r_[static_cast<size_t>(y) * w];
    std::uint16_t* b = &bucket_[static_cast<size_t>(y) * w];
    for (int x = 0; x < w; ++x) {
      const float dx = x - tip_px.x;
      const float ri = a[x] + dist_scale_ * std::sqrt(dx * dx + dy2);
      r[x] = ri;
      const int bi = static_cast<int>((ri - rlo) * inv);
      b[x] = static_cast<std::uint16_t>(std::clamp(bi, 0, kBuckets - 1));
    }
  }
  // Pass 2: bucket counts, and the bucket holding rank k = floor(q * (n - 1)).
  std::fill(bucket_count_.begin(), bucket_count_.end(), 0);
  for (size_t i = 0; i < n; ++i) ++bucket_count_[bucket_[i]];
  const double pos = opt_.quantile * static_cast<double>(n - 1);
  const size_t k = static_cast<size_t>(pos);
  size_t cum = 0;
  int bk = 0;
  while (cum + bucket_count_[bk] <= k) cum += bucket_count_[bk++];
  // Pass 3: the k-th smallest inside its bucket, then its successor (numpy's linear quantile).
  // Everything at or above that bucket is a candidate superset (~5% of the image): keep indices.
  size_t m = 0, nc = 0;
  const std::uint16_t bk16 = static_cast<std::uint16_t>(bk);
  for (size_t i = 0; i < n; ++i) {
    if (bucket_[i] < bk16) continue;
    cand_[nc++] = static_cast<std::int32_t>(i);
    if (bucket_[i] == bk16) bucket_buf_[m++] = r_[i];
  }
  const size_t kk = k - cum;
  std::nth_element(bucket_buf_.begin(), bucket_buf_.begin() + kk, bucket_buf_.begin() + m);
  const float lo = bucket_buf_[kk];
  float hi = lo;
  if (k + 1 < n) {
    if (kk + 1 < m) {
      hi = *std::min_element(bucket_buf_.begin() + kk + 1, bucket_buf_.begin() + m);
    } else {  // rare: the successor opens a later bucket
      hi = std::numeric_limits<float>::infinity();
      for (size_t i = 0; i < n; ++i)
        if (bucket_[i] > bk16) hi = std::min(hi, r_[i]);
    }
  }
  const float q = static_cast<float>(lo + (pos - k) * (hi - lo));
  TargetResult out;
  out.reward_quantile = q;
  // Pass 4: the candidate closest to the tip (strictly above Q; >= when nothing is, e.g. a flat
  // map). Ties go to the first pixel in row-major order, as in reference_target.
  for (int pass = 0; pass < 2 && out.num_candidates == 0; ++pass) {
    float best = std::numeric_limits<float>::infinity();
    for (size_t j = 0; j < nc; ++j) {
      const std::int32_t i = cand_[j];
      const float ri = r_[i];
      if (!(pass == 0 ? ri > q : ri >= q)) continue;
      ++out.num_candidates;
      const int y = i / w, x = i - y * w;
      const float dx = x - tip_px.x, dy = y - tip_px.y;
      const float d2 = dx * dx + dy * dy;
      if (d2 < best) {
        best = d2;
        out.target_px = {x, y};
        out.reward = ri;
      }
    }
  }
  return out;
}

ViewDecision ViewGenerator::update(const cv::Point2f& tip_px) noexcept {
  ViewDecision d;
  if (!std::isfinite(tip_px.x) || !std::isfinite(tip_px.y)) {
    d.valid = false;
    d.mode = ViewMode::kHold;
    d.target_px = last_tip_px_;
    return d;
  }
  d.valid = true;
  last_tip_px_ = tip_px;
  const float dist_region = distance_to_region(tip_px);
  if (holding_) {
    // Criterion 1 with hysteresis: stay put until the tip is clearly out of the region (and, for
    // a hold entered by arriving at a target outside the region, clearly away from that spot).
    const bool out_of_region = dist_region > hysteresis_px_;
    const bool away_from_anchor =
        !have_anchor_ || cv::norm(tip_px - anchor_px_) > arrive_px_ + hysteresis_px_;
    if (!(out_of_region && away_from_anchor)) {
      d.mode = ViewMode::kHold;
      d.target_px = tip_px;
      return d;
    }
    holding_ = false;
    have_anchor_ = false;
  } else if (dist_region <= 0.0f) {
    holding_ = true;
    have_target_ = false;
    d.mode = ViewMode::kHold;
    d.target_px = tip_px;
    return d;
  } else if (have_target_ && cv::norm(tip_px - target_px_) <= arrive_px_) {
    holding_ = true;
    have_anchor_ = true;
    anchor_px_ = target_px_;
    have_target_ = false;
    d.mode = ViewMode::kHold;
    d.target_px = tip_px;
    return d;
  }
  const TargetResult t = compute_target(tip_px);
  target_px_ = cv::Point2f(static_cast<float>(t.target_px.x), static_cast<float>(t.target_px.y));
  have_target_ = true;
  d.mode = ViewMode::kMove;
  d.new_target = true;
  d.target_px = target_px_;
  d.reward = t.reward;
  d.reward_quantile = t.reward_quantile;
  return d;
}

void TargetDepthOptions::validate() const {
  if (!(min_depth_m > 0.0) || !(max_depth_m >= min_depth_m) || !std::isfinite(max_depth_m))
    throw std::invalid_argument(
        "target depth interval must satisfy 0 < min_depth_m <= max_depth_m");
}

double target_depth_m(double tip_depth_m, const TargetDepthOptions& opt) noexcept {
  return std::clamp(tip_depth_m, opt.min_depth_m, opt.max_depth_m);
}

double depth_error_m(double tip_depth_m, const TargetDepthOptions& opt) noexcept {
  return tip_depth_m - target_depth_m(tip_depth_m, opt);
}

}  // namespace lapfov::planning
