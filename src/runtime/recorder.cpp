#include "lapfov/runtime/recorder.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/sequence_recorder.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/robot/latest_value.hpp"

namespace lapfov::runtime {

using core::Mat4;
using core::Vec3;
using core::Vec6;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kModeNames[] = {"drive", "follow"};
constexpr std::size_t kHistory = 1024;  // pose samples kept: 8 s at 125 Hz

struct Snapshot {
  double time_s = -1.0;
  Mat4 T_base_ee = Mat4::Identity();
};

}  // namespace

RecordMode parse_record_mode(const std::string& s) {
  return core::enum_parse<RecordMode>(s, kModeNames, "record mode");
}
const char* to_string(RecordMode m) noexcept {
  return core::enum_name(m, kModeNames);
}

void RecordConfig::validate() const {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(what);
  };
  need(!out.empty(), "--out: no output file given");
  need(!sequence.empty() && sequence.find('/') == std::string::npos,
       "--name: a sequence name without '/'");
  need(path.frames >= 2, "--frames must be at least 2");
  need(path.step_m > 2 * settle_m && path.step_m <= 0.01,
       "--step-mm must be above twice the settle tolerance and at most 10");
  need(path.pivot_amplitude >= 0 && path.pivot_amplitude < 0.5, "--pivot-deg must be in [0, 26)");
  need(path.pivot_amplitude > 0 || path.insertion_amplitude_m > 0,
       "--pivot-deg and --insertion-mm cannot both be 0 (the scope would not move)");
  need(path.insertion_amplitude_m >= 0 && path.insertion_amplitude_m <= 0.05,
       "--insertion-mm must be in [0, 50]");
  need(move_speed_mps > 0 && move_speed_mps <= limits.max_linear_speed_mps,
       "--move-speed must be positive and within --max-linear-speed");
  need(settle_m > 0 && settle_rad > 0, "settle tolerances must be positive");
  need(stop_timeout_s > 0, "--stop-timeout must be positive");
  need(duration_s > 0, "--duration must be positive");
  need(min_step_m >= 0, "--min-step-mm must be non-negative");
  need(time_scale > 0, "--time-scale must be positive");
  need(p_base_trocar.allFinite(), "the trocar point is not finite");
  const std::size_t nd = dist.size();
  need(nd == 0 || nd == 4 || nd == 5 || nd == 8 || nd == 12 || nd == 14,
       "dist: OpenCV takes 4, 5, 8, 12 or 14 distortion coefficients");
  limits.validate();
}

Mat4 interpolate_pose(const double* t, const Mat4* T, std::size_t n, double t_s,
                      double* gap_s) noexcept {
  if (n == 0) {
    if (gap_s) *gap_s = INFINITY;  // no sample: as far from one as can be
    return Mat4::Identity();
  }
  const std::size_t hi = static_cast<std::size_t>(std::lower_bound(t, t + n, t_s) - t);
  if (hi == 0 || hi == n) {
    const std::size_t i = hi == 0 ? 0 : n - 1;
    if (gap_s) *gap_s = std::abs(t_s - t[i]);
    return T[i];
  }
  const std::size_t lo = hi - 1;
  if (gap_s) *gap_s = std::min(t_s - t[lo], t[hi] - t_s);
  const double span = t[hi] - t[lo];
  return span > 0 ? core::interpolate(T[lo], T[hi], (t_s - t[lo]) / span) : T[hi];
}

struct Recorder::Impl {
  RecordConfig cfg;
  data::FrameSource& source;
  robot::RobotBackend& backend;
  const perception::SegmentationModel* tool_seg;
  data::LiveCamera* camera = nullptr;  // a live camera: stamps on the host clock
  data::SequenceRecorder file;
  std::vector<Mat4> stops;  // drive: flange poses to stop at

  // Shared between the threads.
  robot::LatestValue<Snapshot> snapshot;
  std::mutex history_mutex;
  double hist_t[kHistory] = {};
  Mat4 hist_T[kHistory];
  std::size_t hist_n = 0, hist_head = 0;  // ring: hist_head is the oldest once full
  std::atomic<int> stop_index{0};         // drive: the stop the arm is at or moving to
  std::atomic<double> settled_at{NAN};    // robot time the arm settled at stop_index; NaN: moving
  std::atomic<int> captured{0};           // drive: stops whose frame is written
  std::atomic<bool> done{false};
  bool ran = false;
  std::mutex failure_mutex;
  std::string failure;

  Impl(const RecordConfig& c, data::FrameSource& s, robot::RobotBackend& b,
       const perception::SegmentationModel* seg)
      : cfg(c), source(s), backend(b), tool_seg(seg), file(c.out, sequence_meta(c, s, seg)) {}

  // Checks everything before the file is created.
  static data::SequenceMeta sequence_meta(const RecordConfig& c, const data::FrameSource& source,
                                          const perception::SegmentationModel* seg) {
    c.validate();
    if (source.recorded())
      throw std::invalid_argument("--source: a recording cannot be recorded again (use a camera)");
    const cv::Size size = source.frame_size();
    if (size.width != c.camera.width || size.height != c.camera.height)
      throw std::invalid_argument(
          source.describe() + " delivers " + std::to_string(size.width) + "x" +
          std::to_string(size.height) + " frames, the calibration is for " +
          std::to_string(c.camera.width) + "x" + std::to_string(c.camera.height));
    data::SequenceMeta m;
    m.name = c.sequence;
    m.width = c.camera.width;
    m.height = c.camera.height;
    m.K = c.camera.K();
    if (!c.undistort) m.dist = c.dist;
    m.T_ee_cam = c.T_ee_cam;
    m.has_depth = m.has_tip_mask = c.truth;
    m.has_tool_mask = seg != nullptr;
    return m;
  }

  void fail(const std::string& why) {
    {
      const std::lock_guard<std::mutex> lock(failure_mutex);
      if (failure.empty()) failure = why;
    }
    done = true;
  }

  void log_pose(double t, const Mat4& T) {
    const std::lock_guard<std::mutex> lock(history_mutex);
    const std::size_t i = (hist_head + hist_n) % kHistory;
    hist_t[i] = t;
    hist_T[i] = T;
    if (hist_n < kHistory)
      ++hist_n;
    else
      hist_head = (hist_head + 1) % kHistory;
  }

  // The flange pose at robot time t from the history: the two samples around t are found
  // (binary search) and copied under the lock, so the control thread never waits on a copy.
  Mat4 pose_at(double t, double& gap) {
    double ts[2];
    Mat4 Ts[2];
    std::size_t n = 0;
    {
      const std::lock_guard<std::mutex> lock(history_mutex);
      auto at = [&](std::size_t k) { return (hist_head + k) % kHistory; };
      std::size_t lo = 0, hi = hist_n;  // first sample with time >= t
      while (lo < hi) {
        const std::size_t mid = (lo + hi) / 2;
        if (hist_t[at(mid)] < t)
          lo = mid + 1;
        else
          hi = mid;
      }
      for (std::size_t k = lo > 0 ? lo - 1 : 0; k <= lo && k < hist_n; ++k, ++n) {
        ts[n] = hist_t[at(k)];
        Ts[n] = hist_T[at(k)];
      }
    }
    return interpolate_pose(ts, Ts, n, t, &gap);
  }

  // The flange twist toward `goal` that moves the scope about its trocar: the shaft point at the
  // trocar slides along the shaft (insertion) and is pulled back onto the trocar (RCM error),
  // the body turns with the rotation error; both errors decay at `gain` [1/s].
  Vec6 pivot_twist(const Mat4& T_ee, const Mat4& goal, double gain) const {
    const Mat4 T_cam = T_ee * cfg.T_ee_cam, G_cam = goal * cfg.T_ee_cam;
    const Vec3 axis = T_cam.block<3, 1>(0, 2), c = T_cam.topRightCorner<3, 1>();
    const Vec3& trocar = cfg.p_base_trocar;
    const double L = (c - trocar).dot(axis);
    const double L_goal = (G_cam.topRightCorner<3, 1>() - trocar).dot(G_cam.block<3, 1>(0, 2));
    const Vec3 p_r = c - L * axis;  // the shaft point nearest the trocar
    const Vec3 w =
        gain * core::log_so3(goal.topLeftCorner<3, 3>() * T_ee.topLeftCorner<3, 3>().transpose());
    const Vec3 v_r = gain * (L_goal - L) * axis + gain * (trocar - p_r);
    Vec6 t;
    t << v_r + w.cross(T_ee.topRightCorner<3, 1>() - p_r), w;
    return t;
  }

  void control_loop(RecordSummary& sum, const std::atomic<int>* stop_request);
  void frame_loop(RecordSummary& sum, const RecordHooks& hooks);
};

Recorder::Recorder(const RecordConfig& config, data::FrameSource& source,
                   robot::RobotBackend& backend,
                   const perception::SegmentationModel* tool_segmenter)
    : impl_(std::make_unique<Impl>(config, source, backend, tool_segmenter)) {
  Impl& d = *impl_;
  d.camera = dynamic_cast<data::LiveCamera*>(&source);
}

Recorder::~Recorder() = default;

void Recorder::Impl::control_loop(RecordSummary& sum, const std::atomic<int>* stop_request) {
  control::SafetyLimiter limiter(cfg.limits);
  const double dt = backend.period_s();
  const auto wall_period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(dt / cfg.time_scale));
  auto next_wall = Clock::now();
  const bool drive = cfg.mode == RecordMode::kDrive;
  const double gain = 10.0;  // [1/s]: a 1 mm step settles within 0.1 mm in ~0.25 s
  robot::RobotState st;
  double t0 = NAN, stop_started = NAN;
  Clock::time_point settled_wall = Clock::now();
  long errors = 0;
  bool stopping = false;
  int k = 0;
  while (true) {
    const robot::BackendStatus bs = backend.read_state(st);
    if (bs != robot::BackendStatus::kOk) {
      if (++errors > 25 || bs == robot::BackendStatus::kDisconnected) {
        fail(std::string("robot link lost (") + robot::to_string(bs) + ")");
        break;
      }
    } else {
      errors = 0;
      if (std::isnan(t0)) t0 = st.time_s;
      log_pose(st.time_s, st.T_base_ee);
      snapshot.write({st.time_s, st.T_base_ee});
      ++sum.ticks;
      sum.duration_s = st.time_s - t0;
      const Mat4 T_base_cam = st.T_base_ee * cfg.T_ee_cam;
      const double rcm = core::rcm_state(T_base_cam, cfg.p_base_trocar).error_m.norm();
      sum.max_rcm_error_m = std::max(sum.max_rcm_error_m, rcm);
      const int cap = captured.load();  // once per tick: the frame thread moves it
      if (!stopping) {
        if (stop_request && stop_request->load(std::memory_order_relaxed) != 0) {
          sum.stop_request = stop_request->load();
          sum.stop_reason = "stop request";
          stopping = true;
        } else if (done) {
          stopping = true;  // the frame thread failed
        } else if (!drive && sum.duration_s >= cfg.duration_s) {
          sum.stop_reason = "duration";
          stopping = true;
        } else if (drive && cap >= static_cast<int>(stops.size())) {
          sum.stop_reason = "path done";
          stopping = true;
        }
      }
      Vec6 request = Vec6::Zero();
      if (drive && !stopping) {
        if (cap > k) {  // this stop's frame is written: on to the next
          k = cap;
          settled_at = NAN;  // before the index: the frame thread reads the index first
          stop_index = k;
          stop_started = st.time_s;
        }
        if (std::isnan(stop_started)) stop_started = st.time_s;
        const Mat4& goal = stops[static_cast<std::size_t>(k)];
        const Vec3 e_p = goal.topRightCorner<3, 1>() - st.T_base_ee.topRightCorner<3, 1>();
        const Vec3 e_r = core::log_so3(goal.topLeftCorner<3, 3>() *
                                       st.T_base_ee.topLeftCorner<3, 3>().transpose());
        if (e_p.norm() < cfg.settle_m && e_r.norm() < cfg.settle_rad) {
          if (std::isnan(settled_at.load())) {
            settled_at = st.time_s;
            settled_wall = Clock::now();
          }
          stop_started = st.time_s;  // settled: the move's clock starts again if pushed off
          // The wait for a frame runs in wall time (a model's first inference, a slow renderer
          // under --time-scale): a camera that delivers nothing usable for that long has stalled.
          if (Clock::now() - settled_wall > std::chrono::duration<double>(cfg.stop_timeout_s)) {
            fail("no frame written at stop " + std::to_string(k) + " within " +
                 std::to_string(cfg.stop_timeout_s) + " s of the arm settling (camera stalled, " +
                 "or its frames older than the pose history)");
            stopping = true;
          }
        } else {
          if (!std::isnan(settled_at.load())) settled_at = NAN;  // pushed off: settle again
          request = pivot_twist(st.T_base_ee, goal, gain);
          const double v = request.head<3>().norm(), w = request.tail<3>().norm();
          const double s =
              std::min({1.0, cfg.move_speed_mps / std::max(v, 1e-12),
                        0.5 * cfg.limits.max_angular_speed_radps / std::max(w, 1e-12)});
          request *= s;
        }
        // Only the move counts: once settled the arm waits for the frame thread as long as needed.
        if (st.time_s - stop_started > cfg.stop_timeout_s) {
          fail("stop " + std::to_string(k) + " not reached in " +
               std::to_string(cfg.stop_timeout_s) + " s (position error " +
               std::to_string(1e3 * e_p.norm()) + " mm)");
          stopping = true;
          request.setZero();
        }
      }
      if (drive) {
        control::SafetyInput in;
        in.twist_base_ee = request;
        in.q_rad = st.q_rad;
        in.J_base_ee = control::ur5_jacobian(cfg.ur5, st.q_rad);
        in.rcm_error_m = rcm;
        in.measurement_age_s = 0.0;  // the commands follow the path, not a measurement
        in.dt_s = dt;
        const control::SafetyOutput out = limiter.step(in);
        if (limiter.faulted() && !stopping) {
          fail(std::string("safety limiter: ") + control::to_string(limiter.fault()));
          stopping = true;
        }
        sum.max_linear_speed_mps =
            std::max(sum.max_linear_speed_mps, out.twist_base_ee.head<3>().norm());
        const robot::BackendStatus cs = backend.command_twist(out.twist_base_ee);
        if (cs == robot::BackendStatus::kNotRunning || cs == robot::BackendStatus::kDisconnected ||
            cs == robot::BackendStatus::kJointLimit) {
          // A protective or emergency stop, a joint limit or a lost link: the arm is at rest
          // outside our control; end the run rather than stream commands into it.
          fail(std::string("robot refused the command (") + robot::to_string(cs) + ")");
          break;
        }
        if (stopping && out.twist_base_ee.isZero(0.0)) break;  // at rest: the backend's stop
      } else {
        // Follow mode commands nothing: the arm is moved by hand. Only a simulated arm, whose
        // clock advances with each command (it does not pace itself), is stepped at rest.
        if (!backend.paces_itself()) backend.command_twist(Vec6::Zero());
        if (stopping) break;
      }
    }
    if (!backend.paces_itself()) {
      next_wall += wall_period;
      const auto now = Clock::now();
      if (now > next_wall + wall_period) next_wall = now;  // fell behind: no catch-up burst
      std::this_thread::sleep_until(next_wall);
    }
  }
  if (drive) backend.stop();
  done = true;
}

void Recorder::Impl::frame_loop(RecordSummary& sum, const RecordHooks& hooks) {
  try {
    const bool drive = cfg.mode == RecordMode::kDrive;
    // A live camera's frame is exposed before its stamp: wait one frame period past the settle.
    const double exposure_s = camera ? 1.0 / std::max(1.0, source.nominal_rate_hz()) : 0.0;
    const double max_gap_s = 3.0 * backend.period_s();
    data::SourceFrame f;
    data::Frame out;
    Snapshot snap;
    bool have = false;
    Vec3 last_written = Vec3::Constant(NAN);
    double last_stamp = -INFINITY;
    long consecutive_errors = 0;
    const double frame_period_s = 1.0 / std::max(1e-3, source.nominal_rate_hz());
    double next_frame_t = -INFINITY;
    const int planned = drive ? static_cast<int>(stops.size()) : -1;
    // Undistortion maps onto the same K (empty: frames are written as captured).
    cv::Mat map_x, map_y;
    if (cfg.undistort && !cfg.dist.empty()) {
      cv::Mat K;
      cv::eigen2cv(Eigen::Matrix3d(cfg.camera.K()), K);
      cv::initUndistortRectifyMap(K, cv::Mat(cfg.dist), cv::noArray(), K,
                                  {cfg.camera.width, cfg.camera.height}, CV_32FC1, map_x, map_y);
    }
    while (!done) {
      if (snapshot.read(snap)) have = true;
      // A rendering source is drawn at its nominal rate on the robot clock (a live camera sets
      // the pace itself: grab() waits for its next frame).
      if (!have || (!camera && snap.time_s < next_frame_t)) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        continue;
      }
      if (!camera) next_frame_t = std::max(next_frame_t + frame_period_s, snap.time_s);
      if (!source.grab({snap.time_s, snap.T_base_ee}, f)) {
        if (++consecutive_errors > 10)
          throw std::runtime_error(source.describe() + ": no frame 10 times in a row");
        continue;
      }
      consecutive_errors = 0;
      ++sum.frames_seen;
      double t = snap.time_s;
      if (camera) {  // host capture stamp onto the robot clock: robot time now less its age
        snapshot.read(snap);
        t = snap.time_s - data::capture_age_s(f);
      }
      if (!(t > last_stamp)) continue;
      double gap = 0;
      const Mat4 T = pose_at(t, gap);
      if (gap > max_gap_s) continue;  // no robot state near this frame yet
      const Vec3 c = (T * cfg.T_ee_cam).topRightCorner<3, 1>();
      if (drive) {
        const int k = stop_index.load();
        const double settled = settled_at.load();
        if (captured.load() != k || std::isnan(settled) || t < settled + exposure_s) continue;
        const Vec3 want =
            (stops[static_cast<std::size_t>(k)] * cfg.T_ee_cam).topRightCorner<3, 1>();
        sum.max_path_error_m = std::max(sum.max_path_error_m, (c - want).norm());
      } else if (last_written.allFinite() && (c - last_written).norm() < cfg.min_step_m) {
        continue;
      }
      if (cfg.truth && (f.gt_depth.empty() || f.gt_tip_mask.empty()))
        throw std::runtime_error(source.describe() + " has no ground truth to write (--truth)");
      if (map_x.empty()) {
        out.image = f.rgb;
        out.depth = f.gt_depth;
        out.tip_mask = f.gt_tip_mask;
      } else {
        cv::remap(f.rgb, out.image, map_x, map_y, cv::INTER_LINEAR);
        if (cfg.truth) {
          cv::remap(f.gt_depth, out.depth, map_x, map_y, cv::INTER_NEAREST);
          cv::remap(f.gt_tip_mask, out.tip_mask, map_x, map_y, cv::INTER_NEAREST);
        }
      }
      if (!cfg.truth) out.depth.release(), out.tip_mask.release();
      if (tool_seg) out.tool_mask = tool_seg->predict_mask(out.image) * 255;  // as synth_phantom
      out.T_base_ee = T;
      out.timestamp_s = t;
      file.append(out);
      sum.max_pose_gap_s = std::max(sum.max_pose_gap_s, gap);
      last_written = c;
      last_stamp = t;
      sum.frames = file.frames_written();
      if (drive) captured = captured.load() + 1;
      if (hooks.frame_written) hooks.frame_written(sum.frames, planned);
    }
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

RecordSummary Recorder::run(const RecordHooks& hooks) {
  Impl& d = *impl_;
  if (d.ran) throw std::logic_error("Recorder::run: a recorder records once");
  d.ran = true;
  RecordSummary sum;
  robot::RobotState s0;
  if (const robot::BackendStatus st = robot::read_first_state(d.backend, s0);
      st != robot::BackendStatus::kOk)
    throw std::runtime_error(std::string("no state from the ") + d.backend.name() +
                             " robot: " + robot::to_string(st));
  if (d.cfg.mode == RecordMode::kDrive) {
    // The path starts at the camera where it stands, through the trocar.
    const Mat4 T_base_cam = s0.T_base_ee * d.cfg.T_ee_cam;
    const Vec3 c = T_base_cam.topRightCorner<3, 1>();
    const Vec3 axis = c - d.cfg.p_base_trocar;
    std::mt19937_64 rng(d.cfg.path_seed);
    core::PivotPathOptions path = d.cfg.path;
    path.anchored = true;  // the first stop is where the arm stands: no unannounced first move
    const std::vector<Mat4> cams =
        core::pivot_path(d.cfg.p_base_trocar, axis.normalized(), axis.norm(),
                         T_base_cam.block<3, 1>(0, 0), path, rng);
    if (static_cast<int>(cams.size()) != d.cfg.path.frames)
      throw std::invalid_argument("the path gives " + std::to_string(cams.size()) + " of " +
                                  std::to_string(d.cfg.path.frames) +
                                  " stops: raise --pivot-deg / --insertion-mm or lower --frames");
    const Mat4 T_cam_ee = core::inverse(d.cfg.T_ee_cam);
    for (const Mat4& Tc : cams) d.stops.push_back(Tc * T_cam_ee);
  }
  std::thread frames([&] { d.frame_loop(sum, hooks); });
  try {
    d.control_loop(sum, hooks.stop);
  } catch (const std::exception& e) {  // the frame thread must still be joined
    d.fail(e.what());
    if (d.cfg.mode == RecordMode::kDrive) d.backend.stop();
  }
  frames.join();
  d.file.close();
  if (!d.failure.empty()) throw std::runtime_error(d.failure);
  return sum;
}

}  // namespace lapfov::runtime
