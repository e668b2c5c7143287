#pragma once
// Pose-logged image sequences in HDF5, format "lapfov.sequence/1" (SPEC §3).
//
//   /                       attr format = "lapfov.sequence/1"
//   /sequences/<name>/images     u8  [N,H,W,3]  RGB, chunked one frame per chunk
//                    /T_base_ee  f64 [N,4,4]
//                    /K          f64 [3,3]
//                    /T_ee_cam   f64 [4,4]
//                    /dist       f64 [k]        optional, OpenCV order
//                    /timestamps f64 [N]
//                    /depth      f32 [N,H,W]    optional, GT z-depth [m], 0 = unknown
//                    /tip_mask   u8  [N,H,W]    optional
//                    /tool_mask  u8  [N,H,W]    optional
//
// Frames are read and written one at a time; a dataset is never loaded whole. A live recording
// of unknown length is written by data::SequenceRecorder (sequence_recorder.hpp), crash-safe.
//
//   lapfov::data::SequenceFile f("seqs.h5");           // validates every sequence on open
//   for (const auto& name : f.names()) {
//     const auto& meta = f.meta(name);
//     lapfov::data::Frame fr = f.read_frame(name, 0);   // image CV_8UC3 RGB, depth CV_32F
//   }
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lapfov/core/camera.hpp"
#include "lapfov/data/errors.hpp"

namespace lapfov::data {

inline constexpr const char* kSequenceFormat = "lapfov.sequence/1";

struct SequenceMeta {
  std::string name;
  int num_frames = 0;
  int height = 0, width = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix4d T_ee_cam = Eigen::Matrix4d::Identity();
  std::vector<double> dist;  ///< empty = no distortion
  bool has_depth = false, has_tip_mask = false, has_tool_mask = false;
  /// Read from a recording that was never closed (data::SequenceRecorder killed or still
  /// running): its frames up to the last complete one.
  bool recovered = false;
};

/// The metadata of `num_frames` frames from `camera` (its size, K and, when it has any, its
/// distortion) mounted at `T_ee_cam`; no ground-truth field is set.
SequenceMeta camera_sequence_meta(const std::string& name, int num_frames,
                                  const core::PinholeCamera& camera,
                                  const Eigen::Matrix4d& T_ee_cam);

/// Which label fields read_frame decodes; the image and the pose always come. Each field is a
/// separate gzip-compressed dataset, so reading only what a caller uses saves its decode (on the
/// phantom's 320x256 frames the three labels cost 1.5x the image: bench_data).
struct FrameFields {
  bool depth = true, tip_mask = true, tool_mask = true;
  static FrameFields all() { return {}; }
  static FrameFields image_only() { return {false, false, false}; }
  static FrameFields tool_mask_only() { return {false, false, true}; }
  static FrameFields depth_and_tip() { return {true, true, false}; }
};

struct Frame {
  cv::Mat image;      ///< CV_8UC3, RGB order
  cv::Mat depth;      ///< CV_32FC1 [m], empty if absent
  cv::Mat tip_mask;   ///< CV_8UC1, empty if absent
  cv::Mat tool_mask;  ///< CV_8UC1, empty if absent
  Eigen::Matrix4d T_base_ee = Eigen::Matrix4d::Identity();
  double timestamp_s = 0.0;
};

/// Read access to a sequence file. Opening validates the format attribute and, for every
/// sequence, the presence, dtype and shape of every field, frame-count agreement, and that every
/// pose is finite and rigid. Errors throw DataError naming file, group and field.
class SequenceFile {
 public:
  explicit SequenceFile(const std::string& path);
  ~SequenceFile();
  SequenceFile(SequenceFile&&) noexcept;
  SequenceFile& operator=(SequenceFile&&) noexcept;

  const std::string& path() const;
  const std::vector<std::string>& names() const;
  const SequenceMeta& meta(const std::string& name) const;
  /// All poses of a sequence (small: N x 16 doubles), T_base_ee.
  const std::vector<Eigen::Matrix4d>& poses(const std::string& name) const;
  const std::vector<double>& timestamps(const std::string& name) const;
  /// Reads frame i: the image, and those of depth/masks that are both present and requested
  /// (a requested field the sequence lacks stays empty).
  Frame read_frame(const std::string& name, int i, FrameFields fields = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes sequences frame by frame. A sequence is begun with its metadata (N, H, W, K, T_ee_cam,
/// which label fields it carries) and then exactly N frames are appended.
class SequenceWriter {
 public:
  /// Creates (truncates) `path`.
  explicit SequenceWriter(const std::string& path);
  ~SequenceWriter();
  SequenceWriter(SequenceWriter&&) noexcept;
  SequenceWriter& operator=(SequenceWriter&&) noexcept;

  void begin_sequence(const SequenceMeta& meta);
  /// Appends the next frame of the current sequence; sizes/types must match the metadata.
  void append(const Frame& frame);
  /// Closes the current sequence; throws if fewer frames than announced were appended.
  void end_sequence();
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lapfov::data
