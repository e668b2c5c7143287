#pragma once
// A crash-safe writer of one lapfov.sequence/1 sequence of unknown length, for live recording
// (`record_sequence`, SPEC §4). Each append() leaves the frame on disk before it returns: a
// recording that is killed part-way (SIGKILL, power cut of the process, not of the disk) keeps
// every frame already appended and opens with data::SequenceFile, which reads it up to its last
// complete frame (SequenceMeta::recovered). Closed normally, the file is an ordinary sequence file.
//
// How: the file is written in HDF5's single-writer/multiple-reader mode (HDF5 >= 1.10 file
// format), every per-frame dataset grows by one row per frame, and each frame is flushed with its
// timestamp last, so the timestamps' length counts the complete frames.
//
//   lapfov::data::SequenceRecorder rec("rec.h5", meta);   // meta.num_frames is ignored
//   for (each frame) rec.append(frame);                   // durable when it returns
//   rec.close();
#include <memory>
#include <string>

#include "lapfov/data/sequence.hpp"

namespace lapfov::data {

class SequenceRecorder {
 public:
  /// Creates (truncates) `path` with one sequence described by `meta` (name, size, K, T_ee_cam,
  /// dist and which label fields it carries; num_frames is ignored). Throws DataError on a bad
  /// name, size or calibration, or when the file cannot be created.
  SequenceRecorder(const std::string& path, const SequenceMeta& meta);
  ~SequenceRecorder();  ///< closes (never throws)
  SequenceRecorder(SequenceRecorder&&) noexcept;
  SequenceRecorder& operator=(SequenceRecorder&&) noexcept;

  /// Appends and flushes one frame: sizes/types as in the metadata, a rigid pose, a finite
  /// timestamp later than the previous frame's. Throws DataError naming the field otherwise
  /// (nothing of the refused frame is kept).
  void append(const Frame& frame);
  int frames_written() const;
  const std::string& path() const;
  /// Ends the recording; the file then opens as an ordinary sequence file.
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lapfov::data
