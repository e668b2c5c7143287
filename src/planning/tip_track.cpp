#include "lapfov/planning/tip_track.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/tracking.hpp>

#include "lapfov/core/enum_names.hpp"

namespace lapfov::planning {

namespace {
constexpr const char* kTipRuleNames[] = {"largest", "distal"};  // build_heatmap --tip-mode's names
}  // namespace

TipRule parse_tip_rule(const std::string& s) {
  return core::enum_parse<TipRule>(s, kTipRuleNames, "--tip-mode");
}
const char* to_string(TipRule r) noexcept {
  return core::enum_name(r, kTipRuleNames);
}

void TipTrackOptions::validate() const {
  if (!std::isfinite(max_jump_diag_per_frame))
    throw std::invalid_argument("max_jump_diag_per_frame must be finite");
  if (reacquire_after < 1) throw std::invalid_argument("reacquire_after must be >= 1");
  if (!(min_area_frac >= 0.0) || !(max_area_frac > min_area_frac) || max_area_frac > 1.0)
    throw std::invalid_argument("need 0 <= min_area_frac < max_area_frac <= 1");
  if (max_bridge_frames < 0) throw std::invalid_argument("max_bridge_frames must be >= 0");
  if (yield_to_largest_after < 0)
    throw std::invalid_argument("yield_to_largest_after must be >= 0");
  if (!(box_diag > 0.0) || box_diag > 0.5)
    throw std::invalid_argument("box_diag must be in (0, 0.5]");
}

namespace {

// The farthest pixel of component `label` from where it enters the view (the mean of its
// pixels nearest the edge of the view: the image border, or the field stop where there is one;
// whole pixels of distance, so a straight border gives a run of equally near pixels).
cv::Point2d distal_point(const cv::Mat& labels, const cv::Mat& stats, int label,
                         const std::optional<FieldStop>& stop) {
  const cv::Rect box(stats.at<int>(label, cv::CC_STAT_LEFT), stats.at<int>(label, cv::CC_STAT_TOP),
                     stats.at<int>(label, cv::CC_STAT_WIDTH),
                     stats.at<int>(label, cv::CC_STAT_HEIGHT));
  int min_border = std::numeric_limits<int>::max();
  cv::Point2d entry(0, 0);
  int on_border = 0;
  for (int y = box.y; y < box.br().y; ++y) {
    const int* l = labels.ptr<int>(y);
    for (int x = box.x; x < box.br().x; ++x) {
      if (l[x] != label) continue;
      const int d = static_cast<int>(distance_to_view_edge(cv::Point2d(x, y), labels.size(), stop));
      if (d < min_border) {
        min_border = d;
        entry = {0, 0};
        on_border = 0;
      }
      if (d == min_border) {
        entry += cv::Point2d(x, y);
        ++on_border;
      }
    }
  }
  entry *= 1.0 / on_border;
  double far = -1.0;
  cv::Point2d best;
  for (int y = box.y; y < box.br().y; ++y) {
    const int* l = labels.ptr<int>(y);
    for (int x = box.x; x < box.br().x; ++x)
      if (l[x] == label) {
        const double d = std::hypot(x - entry.x, y - entry.y);
        if (d > far) {
          far = d;
          best = {static_cast<double>(x), static_cast<double>(y)};
        }
      }
  }
  return best;
}

int largest_component(const cv::Mat& stats, int n) {
  int best = 1;
  for (int i = 2; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
  return best;
}

void check_mask(const cv::Mat& mask, const char* who) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw std::invalid_argument(std::string(who) + ": need a CV_8UC1 mask");
}

}  // namespace

std::optional<TipDetection> distal_tip_point(const cv::Mat& mask,
                                             const std::optional<FieldStop>& stop) {
  check_mask(mask, "distal_tip_point");
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask != 0, labels, stats, centroids, 8, CV_32S);
  if (n <= 1) return std::nullopt;
  const int best = largest_component(stats, n);
  TipDetection det;
  det.area_px = stats.at<int>(best, cv::CC_STAT_AREA);
  det.px = distal_point(labels, stats, best, stop);
  return det;
}

struct TipTracker::Impl {
  TipTrackOptions opt;
  bool have_last = false;
  cv::Point2d last_px;
  int frames_since_last = 0;  // frames since the last accepted/bridged position
  int consecutive_rejects = 0;
  int bridged_run = 0;
  int largest_elsewhere = 0;  // consecutive frames with the largest component beyond the gate
  cv::Mat last_frame;         // frame of the last accepted detection (lazy tracker init)
  cv::Ptr<cv::Tracker> tracker;
  cv::Point2d box_offset;  // tip - box centre at init, in box units
  bool tracker_failed = false;
  cv::Mat labels, stats, centroids;  // update_mask's buffers, reused
  std::optional<FieldStop> field_stop;

  double allowed_jump_px(cv::Size s) const {
    const double diag = std::hypot(s.width, s.height);
    return opt.max_jump_diag_per_frame * diag * std::max(1, frames_since_last);
  }
  bool is_jump(const cv::Point2d& p, cv::Size s) const {
    if (!have_last || opt.max_jump_diag_per_frame <= 0.0) return false;
    const double allowed = std::min(allowed_jump_px(s), std::hypot(s.width, s.height));
    return cv::norm(p - last_px) > allowed;
  }
  void accept(const cv::Mat& frame, const cv::Point2d& p) {
    have_last = true;
    last_px = p;
    frames_since_last = 0;
    consecutive_rejects = 0;
    bridged_run = 0;
    if (opt.max_bridge_frames > 0) frame.copyTo(last_frame);  // the tracker starts from it
    tracker.reset();
    tracker_failed = false;
  }
  std::optional<cv::Point2d> bridge(const cv::Mat& frame) {
    if (opt.max_bridge_frames == 0 || !have_last || tracker_failed || last_frame.empty() ||
        bridged_run >= opt.max_bridge_frames || last_frame.size() != frame.size())
      return std::nullopt;
    const cv::Size s = frame.size();
    if (!tracker) {
      const int side = std::max(8, static_cast<int>(opt.box_diag * std::hypot(s.width, s.height)));
      cv::Rect box(cvRound(last_px.x) - side / 2, cvRound(last_px.y) - side / 2, side, side);
      box &= cv::Rect(0, 0, s.width, s.height);
      if (box.width < 4 || box.height < 4) return std::nullopt;
      const cv::Point2d c(box.x + box.width / 2.0, box.y + box.height / 2.0);
      box_offset = {(last_px.x - c.x) / box.width, (last_px.y - c.y) / box.height};
      cv::TrackerCSRT::Params params;
      params.use_segmentation = false;  // the tip region is tiny; colour segmentation hurts
      tracker = cv::TrackerCSRT::create(params);
      tracker->init(last_frame, box);
    }
    cv::Rect box;
    if (!tracker->update(frame, box) || box.width <= 0 || box.height <= 0) {
      tracker_failed = true;
      return std::nullopt;
    }
    const cv::Point2d p(box.x + box.width / 2.0 + box_offset.x * box.width,
                        box.y + box.height / 2.0 + box_offset.y * box.height);
    if (p.x < 0 || p.y < 0 || p.x > s.width - 1 || p.y > s.height - 1 || is_jump(p, s)) {
      tracker_failed = true;
      return std::nullopt;
    }
    return p;
  }
};

TipTracker::TipTracker(const TipTrackOptions& opt) : impl_(std::make_unique<Impl>()) {
  opt.validate();
  impl_->opt = opt;
}
TipTracker::~TipTracker() = default;
TipTracker::TipTracker(TipTracker&&) noexcept = default;
TipTracker& TipTracker::operator=(TipTracker&&) noexcept = default;

void TipTracker::set_field_stop(const std::optional<FieldStop>& stop) {
  impl_->field_stop = stop;
}

void TipTracker::reset() {
  const TipTrackOptions opt = impl_->opt;
  impl_ = std::make_unique<Impl>();
  impl_->opt = opt;
}

TipObservation TipTracker::update(const cv::Mat& frame, const std::optional<TipDetection>& det,
                                  int frame_step) {
  if (frame.empty() || frame.type() != CV_8UC3)
    throw std::invalid_argument("TipTracker: need a CV_8UC3 frame");
  if (frame_step < 1) throw std::invalid_argument("TipTracker: frame_step must be >= 1");
  Impl& m = *impl_;
  m.frames_since_last += frame_step;
  TipObservation obs;
  if (det) {
    const double area = static_cast<double>(frame.rows) * frame.cols;
    const cv::Point2d p = det->px;
    const bool finite_inside = std::isfinite(p.x) && std::isfinite(p.y) && p.x >= -0.5 &&
                               p.y >= -0.5 && p.x <= frame.cols - 0.5 && p.y <= frame.rows - 0.5;
    const bool area_ok =
        det->area_px >= m.opt.min_area_frac * area && det->area_px <= m.opt.max_area_frac * area;
    bool ok = finite_inside && area_ok;
    if (ok && m.is_jump(p, frame.size())) {
      // A jump: rejected, unless it keeps happening (then the old lock was the outlier).
      ok = ++m.consecutive_rejects >= m.opt.reacquire_after;
    }
    if (ok) {
      m.accept(frame, p);
      obs.source = TipSource::kSegmenter;
      obs.px = p;
      obs.area_px = det->area_px;
      return obs;
    }
    obs.rejected_detection = true;
  }
  if (auto p = m.bridge(frame)) {
    m.last_px = *p;
    m.frames_since_last = 0;
    ++m.bridged_run;
    obs.source = TipSource::kTracker;
    obs.px = *p;
  }
  return obs;
}

TipObservation TipTracker::update_mask(const cv::Mat& frame, const cv::Mat& mask, int frame_step) {
  check_mask(mask, "TipTracker");
  if (mask.size() != frame.size())
    throw std::invalid_argument("TipTracker: mask and frame sizes differ");
  Impl& m = *impl_;
  const int n =
      cv::connectedComponentsWithStats(mask != 0, m.labels, m.stats, m.centroids, 8, CV_32S);
  std::optional<TipDetection> det;
  if (n > 1) {
    auto point_of = [&](int i) {
      return m.opt.rule == TipRule::kDistal
                 ? distal_point(m.labels, m.stats, i, m.field_stop)
                 : cv::Point2d(m.centroids.at<double>(i, 0), m.centroids.at<double>(i, 1));
    };
    int best = largest_component(m.stats, n);
    cv::Point2d best_px = point_of(best);
    if (m.opt.nearest_component && m.have_last && n > 2) {
      const int largest = best;
      const cv::Point2d largest_px = best_px;
      double best_d = std::numeric_limits<double>::infinity();
      for (int i = 1; i < n; ++i) {
        const cv::Point2d p = i == largest ? largest_px : point_of(i);
        const double d = cv::norm(p - m.last_px);
        if (d < best_d) best = i, best_d = d, best_px = p;
      }
      if (best != largest && m.is_jump(largest_px, mask.size())) {
        if (m.opt.yield_to_largest_after > 0 &&
            ++m.largest_elsewhere >= m.opt.yield_to_largest_after) {
          m.have_last = false;  // a fresh acquisition: no gate against the old lock
          m.largest_elsewhere = 0;
          best = largest;
          best_px = largest_px;
        }
      } else {
        m.largest_elsewhere = 0;
      }
    } else {
      m.largest_elsewhere = 0;
    }
    det = TipDetection{best_px, m.stats.at<int>(best, cv::CC_STAT_AREA)};
  }
  return update(frame, det, frame_step);
}

}  // namespace lapfov::planning
