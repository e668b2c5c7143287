#include "lapfov/data/sequence_recorder.hpp"

#include <cmath>

#include "h5util.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::data {

using h5::Handle;
using h5::Kind;

struct SequenceRecorder::Impl {
  std::string path;
  SequenceMeta meta;
  Handle file, group, images, depth, tip, tool, poses, stamps;
  int written = 0;
  bool partial = false;  // an append failed part-way: some field holds one row too many
  double last_stamp = -INFINITY;

  [[noreturn]] void fail(const std::string& field, const std::string& msg) const {
    throw DataError(path + ": /sequences/" + meta.name + (field.empty() ? "" : "/" + field) + ": " +
                    msg);
  }
};

SequenceRecorder::SequenceRecorder(const std::string& path, const SequenceMeta& m)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.path = path;
  s.meta = m;
  std::string why;
  if (m.name.empty() || m.name.find('/') != std::string::npos)
    s.fail("", "invalid sequence name '" + m.name + "'");
  if (m.height < 1 || m.width < 1) s.fail("", "H, W must be positive");
  if (!core::is_rigid(m.T_ee_cam, 1e-6, &why)) s.fail("T_ee_cam", "not a rigid transform: " + why);
  if (!m.K.allFinite() || !(m.K(0, 0) > 0) || !(m.K(1, 1) > 0)) s.fail("K", "invalid intrinsics");
  {
    h5::QuietErrors quiet;
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
    s.file = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  }
  if (!s.file.valid()) throw DataError(path + ": cannot create file");
  h5::write_string_attr(s.file.get(), "format", kSequenceFormat);
  Handle seqs(H5Gcreate2(s.file.get(), "sequences", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
              H5Gclose);
  s.group = Handle(H5Gcreate2(seqs.get(), m.name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Gclose);
  const hsize_t H = m.height, W = m.width;
  s.images =
      h5::create_growing_dataset(s.group.get(), "images", Kind::kU8, {0, H, W, 3}, {1, H, W, 3}, 1);
  if (m.has_depth)
    s.depth =
        h5::create_growing_dataset(s.group.get(), "depth", Kind::kF32, {0, H, W}, {1, H, W}, 1);
  if (m.has_tip_mask)
    s.tip =
        h5::create_growing_dataset(s.group.get(), "tip_mask", Kind::kU8, {0, H, W}, {1, H, W}, 1);
  if (m.has_tool_mask)
    s.tool =
        h5::create_growing_dataset(s.group.get(), "tool_mask", Kind::kU8, {0, H, W}, {1, H, W}, 1);
  s.poses =
      h5::create_growing_dataset(s.group.get(), "T_base_ee", Kind::kF64, {0, 4, 4}, {64, 4, 4}, 0);
  s.stamps = h5::create_growing_dataset(s.group.get(), "timestamps", Kind::kF64, {0}, {64}, 0);
  h5::write_matrix(s.group.get(), "K", m.K);
  h5::write_matrix(s.group.get(), "T_ee_cam", m.T_ee_cam);
  if (!m.dist.empty()) {
    Handle D = h5::create_dataset(s.group.get(), "dist", Kind::kF64, {m.dist.size()}, {}, 0);
    h5::write_all(D.get(), Kind::kF64, m.dist.data());
  }
  // From here on no object is created: the file is consistent on disk after every flush.
  if (H5Fstart_swmr_write(s.file.get()) < 0) throw DataError(path + ": cannot start SWMR writing");
}

SequenceRecorder::~SequenceRecorder() {
  try {
    close();
  } catch (...) {
    // Every appended frame is already on disk; closing only clears the open-for-writing mark.
  }
}
SequenceRecorder::SequenceRecorder(SequenceRecorder&&) noexcept = default;
SequenceRecorder& SequenceRecorder::operator=(SequenceRecorder&&) noexcept = default;

void SequenceRecorder::append(const Frame& f) {
  Impl& s = *impl_;
  if (!s.file.valid()) throw std::logic_error("SequenceRecorder: append after close");
  const std::string at = "frame " + std::to_string(s.written);
  auto check = [&](const cv::Mat& m, int type, const char* field) {
    if (m.rows != s.meta.height || m.cols != s.meta.width || m.type() != type || !m.isContinuous())
      s.fail(field, at + " has wrong size/type");
  };
  check(f.image, CV_8UC3, "images");
  if (s.meta.has_depth) check(f.depth, CV_32FC1, "depth");
  if (s.meta.has_tip_mask) check(f.tip_mask, CV_8UC1, "tip_mask");
  if (s.meta.has_tool_mask) check(f.tool_mask, CV_8UC1, "tool_mask");
  std::string why;
  if (!core::is_rigid(f.T_base_ee, 1e-6, &why))
    s.fail("T_base_ee", at + " is not a rigid transform: " + why);
  if (!std::isfinite(f.timestamp_s) || !(f.timestamp_s > s.last_stamp))
    s.fail("timestamps", at + ": timestamp " + std::to_string(f.timestamp_s) +
                             " is not finite or not after the previous frame's");
  // Fields first, the timestamp last: its length is the count of complete frames. Each field
  // is written at row `written`, so a failure part-way leaves at most one partial row, which
  // the next append overwrites (and close trims).
  auto put = [&](const Handle& ds, Kind k, const char* field, const void* data) {
    s.partial = true;
    try {
      h5::put_row(ds.get(), k, static_cast<hsize_t>(s.written), data);
    } catch (const std::exception& e) {
      s.fail(field, at + ": " + e.what() + " (disk full?)");
    }
    if (H5Dflush(ds.get()) < 0) s.fail(field, at + ": flush failed (disk full?)");
  };
  put(s.images, Kind::kU8, "images", f.image.data);
  if (s.meta.has_depth) put(s.depth, Kind::kF32, "depth", f.depth.data);
  if (s.meta.has_tip_mask) put(s.tip, Kind::kU8, "tip_mask", f.tip_mask.data);
  if (s.meta.has_tool_mask) put(s.tool, Kind::kU8, "tool_mask", f.tool_mask.data);
  double pose[16];
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) pose[4 * r + c] = f.T_base_ee(r, c);
  put(s.poses, Kind::kF64, "T_base_ee", pose);
  put(s.stamps, Kind::kF64, "timestamps", &f.timestamp_s);
  s.partial = false;
  s.last_stamp = f.timestamp_s;
  ++s.written;
}

int SequenceRecorder::frames_written() const {
  return impl_->written;
}
const std::string& SequenceRecorder::path() const {
  return impl_->path;
}

void SequenceRecorder::close() {
  if (!impl_ || !impl_->file.valid()) return;
  Impl& s = *impl_;
  for (Handle* h : {&s.images, &s.depth, &s.tip, &s.tool, &s.poses, &s.stamps, &s.group})
    h->reset();
  s.file.reset();
  if (!s.partial) return;
  // A failed append left a partial row: trim every field back to the complete frames, so that
  // the closed file is an ordinary sequence file (SWMR mode cannot shrink a dataset).
  s.partial = false;
  h5::QuietErrors quiet;
  Handle f(H5Fopen(s.path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
  if (!f.valid()) return;  // left as it is: the readers take it as a recovered recording
  for (const char* field :
       {"images", "depth", "tip_mask", "tool_mask", "T_base_ee", "timestamps"}) {
    const std::string name = "/sequences/" + s.meta.name + "/" + field;
    if (!h5::exists(f.get(), name)) continue;
    Handle ds = h5::open_dataset(f.get(), name);
    std::vector<hsize_t> d = h5::dims(ds.get());
    d[0] = static_cast<hsize_t>(s.written);
    H5Dset_extent(ds.get(), d.data());
  }
}

}  // namespace lapfov::data
