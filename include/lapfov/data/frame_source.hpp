#pragma once
// Frame sources (SPEC §2, data layer): one interface over every place frames come from, so that
// `deploy`, `build_heatmap` and `import_sequence` read video files, image folders and HDF5
// sequences the same way. The rendered phantom (runtime::SimFrameSource) and a live camera
// (open_camera) are further implementations of the same interface.
//
//   auto src = lapfov::data::open_recording("clip.mp4", {});
//   lapfov::data::SourceFrame f;
//   while (src->grab({}, f)) use(f.rgb);
//
// Every error is a data::DataError naming the path (and frame) that failed.
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lapfov/core/se3.hpp"

namespace lapfov::data {

/// What the consumer knows when it asks for a frame. Recorded sources ignore it; a rendering
/// source draws the scene from `T_base_ee` at time `t_s` (robot clock).
struct FrameRequest {
  double t_s = 0.0;
  core::Mat4 T_base_ee = core::Mat4::Identity();
};

/// One frame and whatever ground truth its source has (empty / NaN where it has none).
struct SourceFrame {
  cv::Mat rgb;      ///< CV_8UC3, RGB order
  long index = 0;   ///< running index over the whole source, from 0 (skipped frames count)
  int segment = 0;  ///< which recording it belongs to (HDF5: the sequence's position)
  double stamp_s = std::numeric_limits<double>::quiet_NaN();  ///< source clock; NaN = unknown
  bool has_pose = false;                          ///< HDF5: the logged flange pose of the frame
  core::Mat4 T_base_ee = core::Mat4::Identity();  ///< valid when has_pose
  cv::Mat gt_depth;     ///< CV_32FC1 [m], 0 = unknown (HDF5 with depth, rendered)
  cv::Mat gt_tip_mask;  ///< CV_8UC1 (HDF5 with tip masks, rendered)
  double true_depth_m = std::numeric_limits<double>::quiet_NaN();  ///< rendered: tool depth

  void clear_truth() {
    has_pose = false;
    gt_depth.release();
    gt_tip_mask.release();
    true_depth_m = std::numeric_limits<double>::quiet_NaN();
  }
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Next frame into `out` (its buffers are reused); false at the end of a recording.
  virtual bool grab(const FrameRequest& req, SourceFrame& out) = 0;
  /// Passes over the next frame without decoding it where the format allows; false at the end.
  virtual bool skip();
  /// Frames per second the source delivers (recorded: its own rate; rendered: the camera's).
  virtual double nominal_rate_hz() const = 0;
  /// Total frames, or -1 when unknown (a live or rendered source; a container without a count).
  virtual long frame_count() const = 0;
  /// Size of the frames it delivers (HDF5: of the first played sequence; later sequences may
  /// differ, a new `segment` marks where).
  virtual cv::Size frame_size() const = 0;
  /// True for video files, folders and HDF5 files: such a source never drives a robot.
  virtual bool recorded() const = 0;
  /// The path or description of the source, for messages and reports.
  virtual std::string describe() const = 0;
};

/// A video file (FFmpeg). The first frame is decoded at open, so a file that is not a video fails
/// here ("PATH: cannot read a frame (not a video?)"), with the decoder's own messages silenced.
/// Rate: the container's (25 Hz when it has none); stamp_s = index / rate. skip() demuxes without
/// decoding. `count_frames`: decode the file once to count its frames exactly (container counts
/// are not reliable for every codec); otherwise frame_count() is the container's estimate (-1 when
/// it has none).
std::unique_ptr<FrameSource> open_video(const std::string& path, bool count_frames = false);

/// The images of a folder (png, jpg, jpeg, bmp, tif, tiff; sorted by name: data::list_images), at
/// `rate_hz`; stamp_s = index / rate_hz. Every image must decode and have the first one's size,
/// checked as it is read (the first at open); skip() does not decode.
std::unique_ptr<FrameSource> open_image_folder(const std::string& dir, double rate_hz = 25.0);

struct Hdf5SourceOptions {
  std::vector<std::string> sequences;    ///< names to play, in order; empty = every sequence
  bool depth = false, tip_mask = false;  ///< ground-truth fields to decode with each frame
};
/// The frames of an HDF5 sequence file (lapfov.sequence/1), with their logged poses, stamps and
/// the requested ground truth; `segment` is the played sequence's position among those played.
/// A requested field that a played sequence lacks is refused at open, naming file, sequence and
/// field. Rate: from the first played sequence's timestamps ((n-1) / span; 10 Hz without a span).
std::unique_ptr<FrameSource> open_hdf5_frames(const std::string& path,
                                              const Hdf5SourceOptions& opt = {});

/// A live camera: a V4L2 device or a GStreamer pipeline through OpenCV's videoio.
struct CameraOptions {
  double rate_hz = 0.0;  ///< nominal rate; 0 = what the device reports (30 Hz if it reports none)
  double open_timeout_s = 5.0;   ///< the first frame must arrive within this at open
  double frame_timeout_s = 1.0;  ///< grab() fails when no new frame arrives within this
  /// After a failed read (device gone, stream ended) the capture thread reopens the camera every
  /// this many seconds; 0 = never (every later grab() fails).
  double reconnect_interval_s = 0.5;
};

/// What a live camera has done so far.
struct CameraStats {
  long captured = 0;   ///< frames read from the device
  long delivered = 0;  ///< frames handed out by grab()
  long dropped = 0;    ///< frames replaced by a newer one before anyone grabbed them
  long errors = 0;     ///< failed grabs (no frame within frame_timeout_s, or disconnected)
  long reconnects = 0;
  bool connected = false;
  std::string last_error;  ///< the latest read or grab failure, empty if none
};

/// A capture thread reads the camera as fast as it delivers and keeps only the latest frame
/// (latest-frame policy: a frame nobody grabbed before the next arrived counts as dropped).
/// Each frame is stamped when its read returns, on the host monotonic clock
/// (std::chrono::steady_clock, seconds): SourceFrame::stamp_s; SourceFrame::index counts every
/// captured frame, so a jump of k means k - 1 dropped. grab() returns the newest frame not yet
/// delivered, waiting up to frame_timeout_s; it returns false (and counts an error, with the
/// reason in stats().last_error) when none comes or the camera is disconnected, which for a live
/// source means "this frame failed", not "the end". A live camera never drives a robot on its
/// own: recorded() is false.
class LiveCamera : public FrameSource {
 public:
  virtual CameraStats stats() const = 0;
};

/// The host monotonic clock a live camera stamps its frames with (std::chrono::steady_clock) [s].
double monotonic_s();
/// How long ago a live camera captured `f` [s] (>= 0; 0 for a frame without a stamp): the
/// runtime maps the stamp onto the robot clock as "robot time now less this age".
double capture_age_s(const SourceFrame& f);

/// Opens `spec`: a device index ("0"), a device path ("/dev/video2") or a GStreamer pipeline
/// ("videotestsrc is-live=true ! video/x-raw,width=640,height=480 ! videoconvert ! appsink";
/// one without an appsink gets "! videoconvert ! video/x-raw,format=BGR ! appsink" appended).
/// Throws DataError "camera SPEC: ..." when it cannot be opened or sends no frame in time.
std::unique_ptr<LiveCamera> open_camera(const std::string& spec, const CameraOptions& opt = {});

/// True if `path` is a file that starts with the HDF5 signature.
bool is_hdf5_file(const std::string& path);

/// Any recording by what `path` is: a folder of images, an HDF5 sequence file (by its signature,
/// or named .h5/.hdf5: then a file that is not HDF5 gets the HDF5 reader's error), or otherwise
/// a video file. A missing path: "PATH: no such file or folder".
struct RecordingOptions {
  double folder_rate_hz = 25.0;
  bool count_video_frames = false;
  Hdf5SourceOptions hdf5;
};
std::unique_ptr<FrameSource> open_recording(const std::string& path,
                                            const RecordingOptions& opt = {});

}  // namespace lapfov::data
