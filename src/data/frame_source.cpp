#include "lapfov/data/frame_source.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "lapfov/data/errors.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/data/sequence.hpp"

namespace lapfov::data {

namespace fs = std::filesystem;

bool FrameSource::skip() {
  SourceFrame scratch;
  return grab({}, scratch);
}

namespace {

const std::string& require_exists(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw DataError(path + ": no such file or folder");
  return path;
}

std::string size_str(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

/// Silences the video decoder while a file is opened or probed: OpenCV's logger is set to silent
/// and fd 2 points at /dev/null (FFmpeg writes there directly), so that a bad file gives our
/// one-line error and nothing else. Restores both on destruction.
class QuietDecoder {
 public:
  QuietDecoder()
      : level_(cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT)),
        saved_(::dup(2)) {
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
      std::fflush(stderr);
      ::dup2(null_fd, 2);
      ::close(null_fd);
    }
  }
  ~QuietDecoder() {
    if (saved_ >= 0) {
      std::fflush(stderr);
      ::dup2(saved_, 2);
      ::close(saved_);
    }
    cv::utils::logging::setLogLevel(level_);
  }
  QuietDecoder(const QuietDecoder&) = delete;
  QuietDecoder& operator=(const QuietDecoder&) = delete;

 private:
  cv::utils::logging::LogLevel level_;
  int saved_;
};

// What the video, folder and HDF5 sources share: a frame size, rate and count fixed at open, the
// index of the frame delivered next, and never a robot to drive.
class RecordedSource : public FrameSource {
 public:
  double nominal_rate_hz() const override { return rate_; }
  long frame_count() const override { return count_; }
  cv::Size frame_size() const override { return size_; }
  bool recorded() const override { return true; }

 protected:
  // A frame's bookkeeping without ground truth: frame `next_` of segment 0, stamped at
  // next_ / rate; `next_` moves on.
  void deliver(SourceFrame& out) {
    out.clear_truth();
    out.index = next_;
    out.segment = 0;
    out.stamp_s = static_cast<double>(next_) / rate_;
    ++next_;
  }

  cv::Size size_;
  double rate_ = 0.0;
  long count_ = -1, next_ = 0;
};

class VideoSource final : public RecordedSource {
 public:
  VideoSource(const std::string& path, bool count_frames) : path_(path) {
    require_exists(path);
    {
      QuietDecoder quiet;
      if (count_frames) {
        // Count by decoding (grab() decodes without the colour conversion): container counts
        // are not reliable for every codec. Then start again from the first frame.
        cap_.open(path, cv::CAP_FFMPEG);
        count_ = 0;
        while (cap_.isOpened() && cap_.grab()) ++count_;
        cap_.release();
      }
      cap_.open(path, cv::CAP_FFMPEG);
      if (!cap_.isOpened() || !cap_.read(first_) || first_.empty())
        throw DataError(path + ": cannot read a frame (not a video?)");
    }
    size_ = first_.size();
    const double fps = cap_.get(cv::CAP_PROP_FPS);
    rate_ = std::isfinite(fps) && fps > 1.0 ? fps : 25.0;
    if (!count_frames) {
      const double n = cap_.get(cv::CAP_PROP_FRAME_COUNT);
      count_ = std::isfinite(n) && n >= 1.0 ? static_cast<long>(n) : -1;
    }
  }

  bool grab(const FrameRequest&, SourceFrame& out) override {
    if (first_.empty()) {
      if (!cap_.read(bgr_) || bgr_.empty()) return false;
      if (bgr_.size() != size_)
        throw DataError(path_ + ": frame " + std::to_string(next_) + " is " +
                        size_str(bgr_.size()) + ", the first is " + size_str(size_));
      cv::cvtColor(bgr_, out.rgb, cv::COLOR_BGR2RGB);
    } else {
      cv::cvtColor(first_, out.rgb, cv::COLOR_BGR2RGB);
      first_.release();
    }
    deliver(out);
    return true;
  }
  bool skip() override {
    if (!first_.empty()) {
      first_.release();
    } else if (!cap_.grab()) {
      return false;
    }
    ++next_;
    return true;
  }
  std::string describe() const override { return path_; }

 private:
  std::string path_;
  cv::VideoCapture cap_;
  cv::Mat first_;  // decoded at open, delivered by the first grab()
  cv::Mat bgr_;
};

class FolderSource final : public RecordedSource {
 public:
  FolderSource(const std::string& dir, double rate_hz) : dir_(dir) {
    if (!(std::isfinite(rate_hz) && rate_hz > 0.0))
      throw std::invalid_argument(dir + ": frame rate must be > 0, got " + std::to_string(rate_hz));
    require_exists(dir);
    files_ = list_images(dir);
    size_ = decode(0).size();
    rate_ = rate_hz;
    count_ = static_cast<long>(files_.size());
  }

  bool grab(const FrameRequest&, SourceFrame& out) override {
    if (next_ >= count_) return false;
    const cv::Mat& bgr = decode(next_);
    if (bgr.size() != size_)
      throw DataError(files_[next_] + ": image is " + size_str(bgr.size()) + ", the first (" +
                      files_[0] + ") is " + size_str(size_));
    cv::cvtColor(bgr, out.rgb, cv::COLOR_BGR2RGB);
    deliver(out);
    return true;
  }
  bool skip() override {
    if (next_ >= count_) return false;
    ++next_;
    return true;
  }
  std::string describe() const override { return dir_; }

 private:
  const cv::Mat& decode(long i) {
    bgr_ = cv::imread(files_[i], cv::IMREAD_COLOR);
    if (bgr_.empty()) throw DataError(files_[i] + ": cannot decode image");
    return bgr_;
  }

  std::string dir_;
  std::vector<std::string> files_;
  cv::Mat bgr_;
};

class Hdf5Source final : public RecordedSource {
 public:
  Hdf5Source(const std::string& path, const Hdf5SourceOptions& opt)
      : file_(require_exists(path)), opt_(opt) {
    count_ = 0;
    names_ = opt.sequences.empty() ? file_.names() : opt.sequences;
    for (const auto& n : names_) {
      const SequenceMeta& m = file_.meta(n);  // throws naming an unknown sequence
      auto require = [&](bool wanted, bool has, const char* field) {
        if (wanted && !has)
          throw DataError(path + ": /sequences/" + n + "/" + field +
                          ": requested ground truth, the sequence has none");
      };
      require(opt.depth, m.has_depth, "depth");
      require(opt.tip_mask, m.has_tip_mask, "tip_mask");
      count_ += m.num_frames;
    }
    const SequenceMeta& m0 = file_.meta(names_.front());
    size_ = {m0.width, m0.height};
    const auto& ts = file_.timestamps(names_.front());
    const double span = ts.size() > 1 ? ts.back() - ts.front() : 0.0;
    rate_ = std::isfinite(span) && span > 0.0 ? (ts.size() - 1) / span : 10.0;
  }

  bool grab(const FrameRequest&, SourceFrame& out) override {
    if (!advance()) return false;
    const std::string& name = names_[seq_];
    Frame fr = file_.read_frame(name, in_seq_, FrameFields{opt_.depth, opt_.tip_mask, false});
    out.clear_truth();
    out.rgb = fr.image;
    out.index = next_;
    out.segment = static_cast<int>(seq_);
    out.stamp_s = fr.timestamp_s;
    out.has_pose = true;
    out.T_base_ee = fr.T_base_ee;
    if (opt_.depth) out.gt_depth = fr.depth;
    if (opt_.tip_mask) out.gt_tip_mask = fr.tip_mask;
    ++in_seq_;
    ++next_;
    return true;
  }
  bool skip() override {
    if (!advance()) return false;
    ++in_seq_;
    ++next_;
    return true;
  }
  std::string describe() const override { return file_.path(); }

 private:
  // Moves to the sequence holding the next frame; false after the last one.
  bool advance() {
    while (seq_ < names_.size() && in_seq_ >= file_.meta(names_[seq_]).num_frames) {
      ++seq_;
      in_seq_ = 0;
    }
    return seq_ < names_.size();
  }

  SequenceFile file_;
  Hdf5SourceOptions opt_;
  std::vector<std::string> names_;
  size_t seq_ = 0;
  int in_seq_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> open_video(const std::string& path, bool count_frames) {
  return std::make_unique<VideoSource>(path, count_frames);
}

std::unique_ptr<FrameSource> open_image_folder(const std::string& dir, double rate_hz) {
  return std::make_unique<FolderSource>(dir, rate_hz);
}

std::unique_ptr<FrameSource> open_hdf5_frames(const std::string& path,
                                              const Hdf5SourceOptions& opt) {
  return std::make_unique<Hdf5Source>(path, opt);
}

double monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double capture_age_s(const SourceFrame& f) {
  return std::isfinite(f.stamp_s) ? std::max(0.0, monotonic_s() - f.stamp_s) : 0.0;
}

namespace {

bool all_digits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

class CameraSource final : public LiveCamera {
 public:
  CameraSource(const std::string& spec, const CameraOptions& opt) : spec_(spec), opt_(opt) {
    if (spec.empty()) throw DataError("camera: empty device or pipeline");
    if (!(opt.frame_timeout_s > 0) || !(opt.open_timeout_s > 0))
      throw DataError("camera " + spec + ": timeouts must be positive");
    std::string why;
    {
      QuietDecoder quiet;  // OpenCV's and GStreamer's own messages: the one line below says it
      if (!open_device(&why)) throw DataError("camera " + spec_ + ": " + why);
    }
    const double fps = cap_.get(cv::CAP_PROP_FPS);
    rate_ = opt.rate_hz > 0 ? opt.rate_hz : (std::isfinite(fps) && fps > 1.0 ? fps : 30.0);
    thread_ = std::thread([this] { capture_loop(); });
    // The first frame fixes the size; a camera that sends none in time is refused.
    std::unique_lock<std::mutex> lock(mutex_);
    const bool got = cv_.wait_for(lock, std::chrono::duration<double>(opt.open_timeout_s),
                                  [this] { return !latest_.empty() || !stats_.connected; });
    if (!got || latest_.empty()) {
      const std::string err = stats_.last_error.empty()
                                  ? "no frame within " + std::to_string(opt.open_timeout_s) + " s"
                                  : stats_.last_error;
      lock.unlock();
      stop();
      throw DataError("camera " + spec_ + ": " + err);
    }
    size_ = latest_.size();
  }
  ~CameraSource() override { stop(); }

  bool grab(const FrameRequest&, SourceFrame& out) override {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool got =
        cv_.wait_for(lock, std::chrono::duration<double>(opt_.frame_timeout_s), [this] {
          return latest_index_ > delivered_index_ || stop_ ||
                 (!stats_.connected && !reconnecting());
        });
    if (!got || latest_index_ <= delivered_index_) {
      ++stats_.errors;
      if (stats_.connected)
        stats_.last_error = "no frame within " + std::to_string(opt_.frame_timeout_s) + " s";
      return false;
    }
    cv::cvtColor(latest_, out.rgb, cv::COLOR_BGR2RGB);
    out.clear_truth();
    out.index = latest_index_;
    out.segment = 0;
    out.stamp_s = latest_stamp_s_;
    delivered_index_ = latest_index_;
    ++stats_.delivered;
    return true;
  }
  bool skip() override {
    SourceFrame scratch;
    return grab({}, scratch);
  }
  double nominal_rate_hz() const override { return rate_; }
  long frame_count() const override { return -1; }
  cv::Size frame_size() const override { return size_; }
  bool recorded() const override { return false; }
  std::string describe() const override { return "camera " + spec_; }
  CameraStats stats() const override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  bool reconnecting() const { return opt_.reconnect_interval_s > 0; }

  // Opens the device or pipeline and reads nothing. Called by the constructor and, after a
  // failure, by the capture thread (which then owns cap_).
  bool open_device(std::string* why) {
    bool ok = false;
    if (all_digits(spec_)) {
      ok = cap_.open(std::stoi(spec_), cv::CAP_V4L2);
    } else if (spec_.rfind("/dev/", 0) == 0) {
      ok = cap_.open(spec_, cv::CAP_V4L2);
    } else {
      std::string pipeline = spec_;
      if (pipeline.find("appsink") == std::string::npos)
        pipeline += " ! videoconvert ! video/x-raw,format=BGR ! appsink";
      ok = cap_.open(pipeline, cv::CAP_GSTREAMER);
    }
    ok = ok && cap_.isOpened();
    const std::lock_guard<std::mutex> lock(mutex_);
    stats_.connected = ok;
    if (!ok) {
      stats_.last_error = all_digits(spec_) || spec_.rfind("/dev/", 0) == 0
                              ? "cannot open the V4L2 device"
                              : "cannot open the GStreamer pipeline";
      if (why) *why = stats_.last_error;
    }
    return ok;
  }

  void capture_loop() {
    cv::Mat frame;
    while (true) {
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (stop_) return;
      }
      const bool ok = cap_.isOpened() && cap_.read(frame) && !frame.empty();
      const double t = monotonic_s();  // stamped as the read returns
      if (ok) {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (latest_index_ > delivered_index_) ++stats_.dropped;
        frame.copyTo(latest_);
        latest_stamp_s_ = t;
        ++latest_index_;
        ++stats_.captured;
        cv_.notify_all();
        continue;
      }
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (stats_.connected) stats_.last_error = "disconnected: cannot read a frame";
        stats_.connected = false;
        cv_.notify_all();
      }
      cap_.release();
      if (!reconnecting()) return;
      // Wait (interruptibly) and try again.
      {
        std::unique_lock<std::mutex> lock(mutex_);
        if (cv_.wait_for(lock, std::chrono::duration<double>(opt_.reconnect_interval_s),
                         [this] { return stop_; }))
          return;
      }
      if (open_device(nullptr)) {
        const std::lock_guard<std::mutex> lock(mutex_);
        ++stats_.reconnects;
      }
    }
  }

  void stop() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      cv_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
    cap_.release();
  }

  std::string spec_;
  CameraOptions opt_;
  cv::VideoCapture cap_;  // read only by the capture thread once it runs
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  cv::Mat latest_;  // BGR, guarded by mutex_
  long latest_index_ = -1, delivered_index_ = -1;
  double latest_stamp_s_ = 0.0;
  CameraStats stats_;
  cv::Size size_;
  double rate_ = 30.0;
};

}  // namespace

std::unique_ptr<LiveCamera> open_camera(const std::string& spec, const CameraOptions& opt) {
  return std::make_unique<CameraSource>(spec, opt);
}

bool is_hdf5_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char sig[8] = {};
  f.read(sig, sizeof sig);
  return f.gcount() == 8 && std::string(sig, 8) == std::string("\x89HDF\r\n\x1a\n", 8);
}

std::unique_ptr<FrameSource> open_recording(const std::string& path, const RecordingOptions& opt) {
  require_exists(path);
  std::error_code ec;
  if (fs::is_directory(path, ec)) return open_image_folder(path, opt.folder_rate_hz);
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  // A file named .h5 that is not HDF5 gets the HDF5 reader's error, not a video decoder's.
  if (is_hdf5_file(path) || ext == ".h5" || ext == ".hdf5") return open_hdf5_frames(path, opt.hdf5);
  return open_video(path, opt.count_video_frames);
}

}  // namespace lapfov::data
