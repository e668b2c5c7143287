#pragma once
// A crash-safe writer of one lapfov.sequence/1 sequence of unknown length, for live recording
// (`record_sequence`, SPEC §4). Each append() hands the frame to the operating system before it
// returns: a recording whose process is killed part-way (SIGKILL, a crash) keeps every frame
// already appended and opens with data::SequenceFile, which reads it up to its last complete
// frame (SequenceMeta::recovered). There is no fsync: an OS crash or power loss may lose the
// latest frames. Closed normally (also after a failed append), the file is an ordinary sequence.
//
// How: the file is written in HDF5's single-writer/multiple-reader mode (the library's latest
// file format: 1.10 with Debian's HDF5), every per-frame dataset grows by one row per frame, and
// each frame is flushed with its timestamp last, so the timestamps' length counts the complete
// frames.
//
//   lapfov::data::SequenceRecorder rec("rec.h5", meta);   // meta.num_frames is ignored
//   for (each frame) rec.append(frame);                   // survives a kill once it returns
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
