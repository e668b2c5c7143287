#include "lapfov/runtime/tip_step.hpp"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include "lapfov/data/errors.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/inference.hpp"
#include "lapfov/perception/seg_infer.hpp"

namespace lapfov::runtime {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The frame's ground truth `what`, or a DataError naming the frame when the source has none.
const cv::Mat& ground_truth(const data::SourceFrame& f, const cv::Mat& truth, const char* what) {
  if (truth.empty())
    throw data::DataError("frame " + std::to_string(f.index) + ": no ground-truth " + what);
  return truth;
}

}  // namespace

// One frame's depth map on a thread of its own: start() hands it the frame, wait() returns the
// map (or rethrows what the network threw). At most one frame in flight; TipStep waits for it
// before returning, so the frame outlives the run.
class TipStep::DepthWorker {
 public:
  explicit DepthWorker(const perception::DepthPredictor& depth)
      : depth_(depth), thread_([this] { loop(); }) {}
  ~DepthWorker() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void start(const cv::Mat& rgb) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return !busy_ || done_; });  // a run nobody collected ends first
      rgb_ = rgb;
      depth_map_.release();
      error_ = nullptr;
      done_ = false;
      busy_ = true;
    }
    cv_.notify_all();
  }
  cv::Mat wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return done_; });
    busy_ = false;
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    return std::move(depth_map_);
  }
  bool busy() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return busy_;
  }
  /// Waits for a run in flight whose map is not wanted (its error too); the time waited [ms].
  double discard() noexcept {
    if (!busy()) return 0.0;
    const auto t0 = Clock::now();
    try {
      wait();
    } catch (...) {
    }
    return ms_since(t0);
  }

 private:
  void loop() {
    perception::adopt_inference_threads();
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      cv_.wait(lock, [this] { return quit_ || (busy_ && !done_); });
      if (quit_) return;
      const cv::Mat rgb = rgb_;
      lock.unlock();
      cv::Mat d;
      std::exception_ptr e;
      try {
        d = depth_.predict(rgb);
      } catch (...) {
        e = std::current_exception();
      }
      lock.lock();
      depth_map_ = std::move(d);
      error_ = e;
      rgb_.release();
      done_ = true;
      cv_.notify_all();
    }
  }

  const perception::DepthPredictor& depth_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  cv::Mat rgb_, depth_map_;
  std::exception_ptr error_;
  bool busy_ = false, done_ = false, quit_ = false;
  std::thread thread_;  // last: starts once everything above exists
};

TipStepOptions TipStepOptions::online(double gate_px, cv::Size image, int reacquire_after) {
  if (!(gate_px >= 0.0)) throw std::invalid_argument("--tip-gate must be >= 0");
  TipStepOptions o;
  const double diag = std::hypot(image.width, image.height);
  o.track.nearest_component = gate_px > 0.0;
  o.track.max_jump_diag_per_frame = gate_px > 0.0 ? gate_px / diag : 0.0;
  o.track.reacquire_after = reacquire_after;
  // A lock that fell on a stray blob (after the tool was unseen long enough for the gate to open)
  // lets go once the segmenter's largest component has stayed elsewhere as long.
  o.track.yield_to_largest_after = gate_px > 0.0 ? reacquire_after : 0;
  o.track.min_area_frac = 0.0;
  o.track.max_area_frac = 1.0;
  o.track.max_bridge_frames = 0;
  return o;
}

TipStep::TipStep(const TipStepOptions& options, const perception::SegmentationModel* seg,
                 const perception::DepthPredictor* depth)
    : opt_(options), seg_(seg), depth_(depth), tracker_(options.track) {
  if (!opt_.gt_mask && !seg_) throw std::invalid_argument("TipStep: no segmenter given");
  if (!opt_.gt_depth && !depth_) throw std::invalid_argument("TipStep: no depth model given");
  planning::check_field_stop_frames(opt_.field_stop_frames,
                                    opt_.track.rule == planning::TipRule::kDistal);
  if (opt_.concurrent_depth && !opt_.gt_mask && !opt_.gt_depth)
    worker_ = std::make_unique<DepthWorker>(*depth_);
}

void TipStep::reset() {
  tracker_.reset();  // the field stop too
  stop_fitter_.clear();
  stop_.reset();
  stop_fitted_ = false;
}

TipStep::~TipStep() = default;

TipResult TipStep::process(const data::SourceFrame& f) {
  const auto t0 = Clock::now();
  if (!worker_) {
    const cv::Mat mask =
        opt_.gt_mask ? ground_truth(f, f.gt_tip_mask, "tip mask") : seg_->predict_mask(f.rgb);
    return finish(f, mask, ms_since(t0), nullptr);
  }
  worker_->start(f.rgb);
  cv::Mat mask;
  try {
    mask = seg_->predict_mask(f.rgb);
  } catch (...) {
    try {
      worker_->wait();  // the frame must outlive the depth run
    } catch (...) {     // the segmenter's error is the one to report
    }
    throw;
  }
  return finish(f, mask, ms_since(t0), worker_.get());
}

void TipStep::warm_up(cv::Size image) {
  const cv::Mat black(image, CV_8UC3, cv::Scalar::all(0));
  if (worker_) worker_->start(black);
  if (!opt_.gt_mask) seg_->predict_mask(black);
  if (worker_)
    worker_->wait();
  else if (!opt_.gt_depth)
    depth_->predict(black);
}

TipResult TipStep::process_mask(const data::SourceFrame& f, const cv::Mat& mask, double seg_ms) {
  return finish(f, mask, seg_ms, nullptr);
}

TipResult TipStep::finish(const data::SourceFrame& f, const cv::Mat& mask, double seg_ms,
                          DepthWorker* running) {
  // A depth run in flight is collected on every path out: where there is no tip, its wait counts
  // as the frame's depth time; should anything throw, the guard collects it (the frame must
  // outlive the run).
  struct Collect {
    DepthWorker* w;
    ~Collect() {
      if (w) w->discard();
    }
  } guard{running};
  if (opt_.field_stop_frames > 0 && !stop_fitted_) {  // the video's circle, from its first frames
    if (stop_fitter_.frames() == 0 || f.rgb.size() == stop_fitter_.size()) stop_fitter_.add(f.rgb);
    if (stop_fitter_.frames() >= opt_.field_stop_frames) {
      stop_ = stop_fitter_.fit();
      // The rule changes where the tip lies (a shaft's end becomes the tip): the lock taken under
      // the old rule is dropped, or the gate would reject the first frames measured by the new one.
      tracker_.reset();
      tracker_.set_field_stop(stop_);
      stop_fitted_ = true;
      stop_fitter_.clear();
    }
  }
  TipResult r;
  r.mask = mask;
  r.seg_ms = seg_ms;
  if (cv::countNonZero(mask) > opt_.max_mask_frac * static_cast<double>(mask.total())) {
    r.implausible = true;  // not a tip: the tracker keeps its lock for the next real mask
    if (running) r.depth_ms = running->discard();
    return r;
  }
  const planning::TipObservation obs = tracker_.update_mask(f.rgb, r.mask);
  r.gated = obs.rejected_detection;
  const auto t1 = Clock::now();
  if (obs.source != planning::TipSource::kNone) {
    r.px = obs.px;
    const cv::Mat depth = opt_.gt_depth ? ground_truth(f, f.gt_depth, "depth")
                          : running     ? running->wait()
                                        : depth_->predict(f.rgb);
    r.depth_m = perception::median_in_mask(depth, r.mask);
    r.found = std::isfinite(r.depth_m);
  } else if (running) {
    running->discard();
  }
  r.depth_ms = ms_since(t1);
  return r;
}

}  // namespace lapfov::runtime
