#include "lapfov/planning/tip_track.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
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

// Component `label` walked from where it enters the view (geodesic, 8-connected steps of 1 and
// sqrt 2): the entry is its pixels nearest the edge of the view (the image border, or the field
// stop where there is one; whole pixels of distance, so a straight border gives a run of equally
// near pixels), split into runs (closer than 3 px joined). Each pixel belongs to the run it is
// nearest along the component; each run's part gives its farthest pixel, its area and that
// walk's length. Along the component rather than straight, so that a hook's bent end is its tip
// and, where two instruments cross and their masks merge, each shaft is walked from its entry.
struct EntryPart {
  cv::Point2d tip;
  int area_px = 0;
  float length = 0.f;
};

std::vector<EntryPart> entry_parts(const cv::Mat& labels, const cv::Mat& stats, int label,
                                   const std::optional<FieldStop>& stop) {
  const cv::Rect box(stats.at<int>(label, cv::CC_STAT_LEFT), stats.at<int>(label, cv::CC_STAT_TOP),
                     stats.at<int>(label, cv::CC_STAT_WIDTH),
                     stats.at<int>(label, cv::CC_STAT_HEIGHT));
  cv::Mat edge(box.size(), CV_32S, cv::Scalar(-1));  // whole-pixel distance to the view's edge
  int min_border = std::numeric_limits<int>::max();
  for (int y = 0; y < box.height; ++y) {
    const int* l = labels.ptr<int>(box.y + y) + box.x;
    for (int x = 0; x < box.width; ++x)
      if (l[x] == label) {
        const int d = static_cast<int>(
            distance_to_view_edge(cv::Point2d(box.x + x, box.y + y), labels.size(), stop));
        edge.at<int>(y, x) = d;
        min_border = std::min(min_border, d);
      }
  }
  // Entry runs: the nearest pixels, dilated by 1 px (3 px gaps join), labelled.
  cv::Mat entry = (edge == min_border), runs;
  cv::dilate(entry, entry, cv::Mat(), cv::Point(-1, -1), 1);
  const int n_runs = cv::connectedComponents(entry, runs, 8, CV_32S) - 1;
  // Multi-source Dijkstra: each pixel's distance to, and run of, its nearest entry.
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::vector<float> dist(static_cast<size_t>(box.area()), kInf);
  std::vector<int> owner(static_cast<size_t>(box.area()), -1);
  using Item = std::pair<float, int>;  // (distance, index in the box)
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (int i = 0; i < box.area(); ++i)
    if (edge.at<int>(i / box.width, i % box.width) == min_border) {
      dist[i] = 0.f;
      owner[i] = runs.at<int>(i / box.width, i % box.width) - 1;
      queue.push({0.f, i});
    }
  std::vector<EntryPart> parts(static_cast<size_t>(n_runs));
  std::vector<int> far(static_cast<size_t>(n_runs), -1);
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (d > dist[i]) continue;
    const int r = owner[i];
    ++parts[r].area_px;
    if (far[r] < 0 || d > dist[far[r]]) far[r] = i;
    const int bx = i % box.width, by = i / box.width;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = bx + dx, ny = by + dy;
        if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= box.width || ny >= box.height ||
            edge.at<int>(ny, nx) < 0)
          continue;
        const float nd = d + (dx != 0 && dy != 0 ? 1.41421356f : 1.f);
        const int j = ny * box.width + nx;
        if (nd < dist[j]) {
          dist[j] = nd;
          owner[j] = r;
          queue.push({nd, j});
        }
      }
  }
  std::vector<EntryPart> out;
  for (int r = 0; r < n_runs; ++r)
    if (far[r] >= 0) {
      parts[r].tip = {static_cast<double>(box.x + far[r] % box.width),
                      static_cast<double>(box.y + far[r] / box.width)};
      parts[r].length = dist[far[r]];
      out.push_back(parts[r]);
    }
  return out;
}

// The component's tip: the far end of its longest walk from an entry.
cv::Point2d distal_point(const cv::Mat& labels, const cv::Mat& stats, int label,
                         const std::optional<FieldStop>& stop) {
  const std::vector<EntryPart> parts = entry_parts(labels, stats, label, stop);
  return std::max_element(parts.begin(), parts.end(),
                          [](const auto& a, const auto& b) { return a.length < b.length; })
      ->tip;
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

std::vector<TipDetection> distal_tip_points(const cv::Mat& mask, int min_area_px,
                                            const std::optional<FieldStop>& stop,
                                            double min_edge_distance_px) {
  check_mask(mask, "distal_tip_points");
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask != 0, labels, stats, centroids, 8, CV_32S);
  std::vector<TipDetection> tips;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) < min_area_px) continue;
    for (const EntryPart& p : entry_parts(labels, stats, i, stop))
      if (p.area_px >= min_area_px &&
          (min_edge_distance_px <= 0.0 ||
           distance_to_view_edge(p.tip, mask.size(), stop) >= min_edge_distance_px))
        tips.push_back({p.tip, p.area_px});
  }
  std::sort(tips.begin(), tips.end(),
            [](const TipDetection& a, const TipDetection& b) { return a.area_px > b.area_px; });
  return tips;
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
    // Distal while locked: of a component's parts (two crossing instruments merge into one),
    // the tip nearest the lock, so that the longer instrument does not take the lock over.
    auto point_of = [&](int i) {
      if (m.opt.rule != TipRule::kDistal)
        return cv::Point2d(m.centroids.at<double>(i, 0), m.centroids.at<double>(i, 1));
      if (!m.have_last) return distal_point(m.labels, m.stats, i, m.field_stop);
      const std::vector<EntryPart> parts = entry_parts(m.labels, m.stats, i, m.field_stop);
      return std::min_element(parts.begin(), parts.end(),
                              [&](const auto& a, const auto& b) {
                                return cv::norm(a.tip - m.last_px) < cv::norm(b.tip - m.last_px);
                              })
          ->tip;
    };
    int best = largest_component(m.stats, n);
    cv::Point2d best_px = point_of(best);
    if (m.opt.nearest_component && m.have_last && n > 2) {
      const int largest = best;
      const cv::Point2d largest_px = best_px;
      double best_d = std::numeric_limits<double>::infinity();
      const double min_area = m.opt.min_area_frac * mask.total();
      for (int i = 1; i < n; ++i) {
        // Distal: a speck the area gate would reject is not walked (the walk costs its area).
        if (m.opt.rule == TipRule::kDistal && i != largest &&
            m.stats.at<int>(i, cv::CC_STAT_AREA) < min_area)
          continue;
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
