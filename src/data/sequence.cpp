#include "lapfov/data/sequence.hpp"

#include <cmath>
#include <map>
#include <sstream>

#include "h5util.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::data {

using h5::Handle;
using h5::Kind;

namespace {

std::string field_path(const std::string& file, const std::string& seq, const std::string& field) {
  return file + ": /sequences/" + seq + (field.empty() ? "" : "/" + field);
}

std::string dims_str(const std::vector<hsize_t>& d) {
  std::ostringstream os;
  os << "[";
  for (size_t i = 0; i < d.size(); ++i) os << (i ? "," : "") << d[i];
  os << "]";
  return os.str();
}

// Row-major f64 [4,4] block -> Eigen (column-major) matrix.
Eigen::Matrix4d mat4_from_rowmajor(const double* p) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = p[4 * r + c];
  return T;
}

void mat_to_rowmajor(const Eigen::MatrixXd& M, double* p) {
  for (int r = 0; r < M.rows(); ++r)
    for (int c = 0; c < M.cols(); ++c) p[M.cols() * r + c] = M(r, c);
}

constexpr hsize_t kMaxFrames = hsize_t{1} << 22;  // 39 h at 30 Hz
constexpr hsize_t kMaxSide = hsize_t{1} << 15;

struct FieldSpec {
  const char* name;
  Kind kind;
  bool required;
};

}  // namespace

// ------------------------------------------------------------------------------------------------
// Reader
// ------------------------------------------------------------------------------------------------

struct SequenceFile::Impl {
  std::string path;
  Handle file;
  std::vector<std::string> names;
  std::map<std::string, SequenceMeta> metas;
  std::map<std::string, std::vector<Eigen::Matrix4d>> poses;
  std::map<std::string, std::vector<double>> stamps;
  struct Datasets {
    Handle images, depth, tip, tool;
  };
  std::map<std::string, Datasets> dsets;
  bool recovered = false;  // a recording that was never closed (SequenceRecorder, killed)

  [[noreturn]] void fail(const std::string& seq, const std::string& field,
                         const std::string& msg) const {
    throw DataError(field_path(path, seq, field) + ": " + msg);
  }

  Handle open_checked(hid_t group, const std::string& seq, const FieldSpec& f,
                      const std::vector<hsize_t>& expected_dims) {
    if (!h5::exists(group, f.name)) {
      if (f.required) fail(seq, f.name, "missing dataset");
      return {};
    }
    Handle ds = h5::open_dataset(group, f.name);
    if (!ds.valid()) fail(seq, f.name, "cannot open dataset");
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    if (!h5::type_is(type.get(), f.kind))
      fail(seq, f.name,
           "wrong dtype " + h5::describe_type(type.get()) + ", expected " + h5::kind_name(f.kind));
    const std::vector<hsize_t> d = h5::dims(ds.get());
    bool ok = d.size() == expected_dims.size();
    for (size_t i = 0; ok && i < d.size(); ++i)
      ok = expected_dims[i] == 0 || d[i] == expected_dims[i];
    if (!ok) {
      std::string exp = "[";
      for (size_t i = 0; i < expected_dims.size(); ++i)
        exp += (i ? "," : "") + (expected_dims[i] ? std::to_string(expected_dims[i]) : "*");
      fail(seq, f.name, "wrong shape " + dims_str(d) + ", expected " + exp + "]");
    }
    return ds;
  }

  void load_sequence(const std::string& name) {
    Handle group(H5Gopen2(file.get(), ("/sequences/" + name).c_str(), H5P_DEFAULT), H5Gclose);
    if (!group.valid()) fail(name, "", "cannot open group");
    SequenceMeta m;
    m.name = name;
    Datasets ds;

    // The timestamps first: a recording still being written flushes every other field of a
    // frame before its timestamp, so the fields opened after it hold at least as many rows.
    Handle t_ds = open_checked(group.get(), name, {"timestamps", Kind::kF64, true}, {0});
    ds.images = open_checked(group.get(), name, {"images", Kind::kU8, true}, {0, 0, 0, 3});
    const auto idims = h5::dims(ds.images.get());
    // An unclosed recording writes each frame's timestamp last: their count is the complete
    // frames, and a field may hold one more, partly written, row.
    const hsize_t N = recovered ? h5::dims(t_ds.get())[0] : idims[0], H = idims[1], W = idims[2];
    // Every pose and time stamp is held (17 doubles a frame), frames are read one at a time:
    // a declared shape beyond these bounds is refused before anything is allocated.
    if (N > kMaxFrames || H > kMaxSide || W > kMaxSide)
      fail(name, "images",
           "shape " + dims_str(idims) + " is beyond what a sequence holds (" +
               std::to_string(kMaxFrames) + " frames of at most " + std::to_string(kMaxSide) +
               " px a side)");
    m.num_frames = static_cast<int>(N);
    m.height = static_cast<int>(H);
    m.width = static_cast<int>(W);
    m.recovered = recovered;
    auto check_rows = [&](const Handle& d, const char* field, const char* what) {
      const hsize_t n = h5::dims(d.get())[0];
      if (recovered ? n < N : n != N)
        fail(name, field,
             "frame-count mismatch: " + std::to_string(n) + " " + what + " for " +
                 std::to_string(N) + (recovered ? " timestamps" : " images"));
    };
    if (recovered && N == 0) fail(name, "", "an interrupted recording with no complete frame");
    // A field stores at least its rows to be read (N frames: an interrupted recording's partial
    // row aside), checked before its H5Dread (h5::storage_problem).
    auto require_stored = [&](const Handle& d, const char* field, hsize_t n) {
      const std::string problem = h5::storage_problem(d.get(), n);
      if (!problem.empty()) fail(name, field, problem);
    };
    check_rows(ds.images, "images", "images");

    Handle pose_ds = open_checked(group.get(), name, {"T_base_ee", Kind::kF64, true}, {0, 4, 4});
    check_rows(pose_ds, "T_base_ee", "poses");
    require_stored(pose_ds, "T_base_ee", N);
    std::vector<double> buf(N * 16);
    try {
      if (N > 0) h5::read_rows(pose_ds.get(), Kind::kF64, 0, N, buf.data());
    } catch (const std::exception& e) {
      fail(name, "T_base_ee", e.what());
    }
    std::vector<Eigen::Matrix4d>& P = poses[name];
    P.reserve(N);
    for (hsize_t i = 0; i < N; ++i) {
      P.push_back(mat4_from_rowmajor(&buf[16 * i]));
      std::string why;
      if (!core::is_rigid(P.back(), 1e-5, &why))
        fail(name, "T_base_ee", "frame " + std::to_string(i) + " is not a rigid transform: " + why);
    }

    Handle K_ds = open_checked(group.get(), name, {"K", Kind::kF64, true}, {3, 3});
    require_stored(K_ds, "K", 3);
    double kbuf[9];
    h5::read_all(K_ds.get(), Kind::kF64, kbuf);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.K(r, c) = kbuf[3 * r + c];
    if (!m.K.allFinite() || !(m.K(0, 0) > 0) || !(m.K(1, 1) > 0) || m.K(2, 2) != 1.0 ||
        m.K(2, 0) != 0.0 || m.K(2, 1) != 0.0)
      fail(name, "K", "not a valid intrinsic matrix (finite, fx, fy > 0, last row [0 0 1])");

    Handle X_ds = open_checked(group.get(), name, {"T_ee_cam", Kind::kF64, true}, {4, 4});
    require_stored(X_ds, "T_ee_cam", 4);
    double xbuf[16];
    h5::read_all(X_ds.get(), Kind::kF64, xbuf);
    m.T_ee_cam = mat4_from_rowmajor(xbuf);
    {
      std::string why;
      if (!core::is_rigid(m.T_ee_cam, 1e-5, &why))
        fail(name, "T_ee_cam", "not a rigid transform: " + why);
    }

    if (h5::exists(group.get(), "dist")) {
      Handle d_ds = open_checked(group.get(), name, {"dist", Kind::kF64, true}, {0});
      m.dist.resize(h5::dims(d_ds.get())[0]);
      require_stored(d_ds, "dist", m.dist.size());
      if (!m.dist.empty()) h5::read_all(d_ds.get(), Kind::kF64, m.dist.data());
      for (double v : m.dist)
        if (!std::isfinite(v)) fail(name, "dist", "non-finite coefficient");
    }

    check_rows(t_ds, "timestamps", "timestamps");
    require_stored(t_ds, "timestamps", N);
    std::vector<double>& T = stamps[name];
    T.resize(N);
    if (N > 0) h5::read_rows(t_ds.get(), Kind::kF64, 0, N, T.data());
    for (hsize_t i = 0; i < N; ++i)
      if (!std::isfinite(T[i]))
        fail(name, "timestamps", "non-finite at frame " + std::to_string(i));

    const hsize_t rows = recovered ? 0 : N;  // recovered: at least N, checked below
    ds.depth = open_checked(group.get(), name, {"depth", Kind::kF32, false}, {rows, H, W});
    ds.tip = open_checked(group.get(), name, {"tip_mask", Kind::kU8, false}, {rows, H, W});
    ds.tool = open_checked(group.get(), name, {"tool_mask", Kind::kU8, false}, {rows, H, W});
    if (ds.depth.valid()) check_rows(ds.depth, "depth", "depth maps");
    if (ds.tip.valid()) check_rows(ds.tip, "tip_mask", "tip masks");
    if (ds.tool.valid()) check_rows(ds.tool, "tool_mask", "tool masks");
    m.has_depth = ds.depth.valid();
    m.has_tip_mask = ds.tip.valid();
    m.has_tool_mask = ds.tool.valid();

    for (const auto& [h, field] : {std::pair<const Handle*, const char*>{&ds.images, "images"},
                                   {&ds.depth, "depth"},
                                   {&ds.tip, "tip_mask"},
                                   {&ds.tool, "tool_mask"}})
      if (h->valid()) require_stored(*h, field, N);

    metas[name] = m;
    dsets[name] = std::move(ds);
  }
};

SequenceMeta camera_sequence_meta(const std::string& name, int num_frames,
                                  const core::PinholeCamera& camera,
                                  const Eigen::Matrix4d& T_ee_cam) {
  SequenceMeta m;
  m.name = name;
  m.num_frames = num_frames;
  m.height = camera.height;
  m.width = camera.width;
  m.K = camera.K();
  m.T_ee_cam = T_ee_cam;
  if (camera.has_distortion()) m.dist.assign(camera.dist.begin(), camera.dist.end());
  return m;
}

SequenceFile::SequenceFile(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  {
    h5::QuietErrors quiet;
    if (H5Fis_hdf5(path.c_str()) <= 0) {
      FILE* f = std::fopen(path.c_str(), "rb");
      if (!f) throw DataError(path + ": cannot open file (missing or unreadable)");
      std::fclose(f);
      throw DataError(path + ": not an HDF5 file (or truncated)");
    }
    impl_->file = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!impl_->file.valid()) {
      // A SequenceRecorder file that was never closed (killed, or still recording) is marked
      // open-for-writing; HDF5's single-writer/multiple-reader mode reads it consistently.
      impl_->file =
          Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT), H5Fclose);
      impl_->recovered = impl_->file.valid();
    }
  }
  if (!impl_->file.valid())
    throw DataError(path + ": cannot open HDF5 file (truncated or corrupt?)");
  const std::string fmt = h5::read_string_attr(impl_->file.get(), "format");
  if (fmt != kSequenceFormat)
    throw DataError(path + ": /: attribute 'format' is '" + fmt + "', expected '" +
                    kSequenceFormat + "'");
  if (!h5::exists(impl_->file.get(), "sequences"))
    throw DataError(path + ": /sequences: missing group");
  h5::QuietErrors quiet;
  Handle seqs(H5Gopen2(impl_->file.get(), "sequences", H5P_DEFAULT), H5Gclose);
  H5G_info_t info{};
  if (!seqs.valid() || H5Gget_info(seqs.get(), &info) < 0)
    throw DataError(path + ": /sequences: not a readable group");
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t len =
        H5Lget_name_by_idx(seqs.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (len < 0)  // a corrupt link table (found by fuzz/fuzz_sequence_h5.cpp)
      throw DataError(path + ": /sequences: entry " + std::to_string(i) +
                      ": unreadable name (file corrupt?)");
    std::string name(static_cast<size_t>(len), '\0');
    H5Lget_name_by_idx(seqs.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), len + 1,
                       H5P_DEFAULT);
    impl_->names.push_back(name);
  }
  if (impl_->names.empty()) throw DataError(path + ": /sequences: no sequences in file");
  for (const auto& n : impl_->names) impl_->load_sequence(n);
}

SequenceFile::~SequenceFile() = default;
SequenceFile::SequenceFile(SequenceFile&&) noexcept = default;
SequenceFile& SequenceFile::operator=(SequenceFile&&) noexcept = default;

const std::string& SequenceFile::path() const {
  return impl_->path;
}
const std::vector<std::string>& SequenceFile::names() const {
  return impl_->names;
}

const SequenceMeta& SequenceFile::meta(const std::string& name) const {
  auto it = impl_->metas.find(name);
  if (it == impl_->metas.end())
    throw DataError(field_path(impl_->path, name, "") + ": no such sequence");
  return it->second;
}

const std::vector<Eigen::Matrix4d>& SequenceFile::poses(const std::string& name) const {
  meta(name);
  return impl_->poses.at(name);
}

const std::vector<double>& SequenceFile::timestamps(const std::string& name) const {
  meta(name);
  return impl_->stamps.at(name);
}

Frame SequenceFile::read_frame(const std::string& name, int i, FrameFields fields) const {
  const SequenceMeta& m = meta(name);
  if (i < 0 || i >= m.num_frames)
    throw std::out_of_range(field_path(impl_->path, name, "images") + ": frame " +
                            std::to_string(i) + " out of range [0," + std::to_string(m.num_frames) +
                            ")");
  const auto& ds = impl_->dsets.at(name);
  Frame f;
  auto read = [&](const Handle& d, const char* field, Kind k, cv::Mat& out, int type) {
    out.create(m.height, m.width, type);
    try {
      h5::read_rows(d.get(), k, static_cast<hsize_t>(i), 1, out.data);
    } catch (const std::exception& e) {
      throw DataError(field_path(impl_->path, name, field) + ": frame " + std::to_string(i) + ": " +
                      e.what());
    }
  };
  read(ds.images, "images", Kind::kU8, f.image, CV_8UC3);
  if (fields.depth && ds.depth.valid()) read(ds.depth, "depth", Kind::kF32, f.depth, CV_32FC1);
  if (fields.tip_mask && ds.tip.valid()) read(ds.tip, "tip_mask", Kind::kU8, f.tip_mask, CV_8UC1);
  if (fields.tool_mask && ds.tool.valid())
    read(ds.tool, "tool_mask", Kind::kU8, f.tool_mask, CV_8UC1);
  f.T_base_ee = impl_->poses.at(name)[i];
  f.timestamp_s = impl_->stamps.at(name)[i];
  return f;
}

// ------------------------------------------------------------------------------------------------
// Writer
// ------------------------------------------------------------------------------------------------

struct SequenceWriter::Impl {
  std::string path;
  Handle file;
  Handle sequences;
  // Current sequence.
  bool open = false;
  SequenceMeta meta;
  int written = 0;
  Handle group, images, depth, tip, tool, poses_ds, stamps_ds;
  std::vector<double> pose_buf, stamp_buf;

  [[noreturn]] void fail(const std::string& field, const std::string& msg) const {
    throw DataError(field_path(path, meta.name, field) + ": " + msg);
  }
};

SequenceWriter::SequenceWriter(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  {
    h5::QuietErrors quiet;
    impl_->file =
        Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  }
  if (!impl_->file.valid()) throw DataError(path + ": cannot create file");
  h5::write_string_attr(impl_->file.get(), "format", kSequenceFormat);
  impl_->sequences = Handle(
      H5Gcreate2(impl_->file.get(), "sequences", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
}

SequenceWriter::~SequenceWriter() {
  try {
    close();
  } catch (...) {
    // Destructors must not throw; an incomplete sequence stays incomplete on disk and is
    // rejected by the reader (frame-count/pose checks), so nothing is silently lost.
  }
}
SequenceWriter::SequenceWriter(SequenceWriter&&) noexcept = default;
SequenceWriter& SequenceWriter::operator=(SequenceWriter&&) noexcept = default;

void SequenceWriter::begin_sequence(const SequenceMeta& m) {
  Impl& s = *impl_;
  if (s.open) throw std::logic_error("SequenceWriter: begin_sequence while another is open");
  s.meta = m;
  if (m.name.empty() || m.name.find('/') != std::string::npos)
    s.fail("", "invalid sequence name '" + m.name + "'");
  if (m.num_frames < 1 || m.height < 1 || m.width < 1) s.fail("", "N, H, W must be positive");
  std::string why;
  if (!core::is_rigid(m.T_ee_cam, 1e-6, &why)) s.fail("T_ee_cam", "not a rigid transform: " + why);
  if (!m.K.allFinite() || !(m.K(0, 0) > 0) || !(m.K(1, 1) > 0)) s.fail("K", "invalid intrinsics");

  s.group =
      Handle(H5Gcreate2(s.sequences.get(), m.name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
             H5Gclose);
  if (!s.group.valid()) s.fail("", "cannot create group (duplicate name?)");
  const hsize_t N = m.num_frames, H = m.height, W = m.width;
  // One chunk per frame so a frame is read with one chunk decode; light deflate keeps files small
  // without making the phantom generator compression-bound.
  s.images = h5::create_dataset(s.group.get(), "images", Kind::kU8, {N, H, W, 3}, {1, H, W, 3}, 1);
  if (m.has_depth)
    s.depth = h5::create_dataset(s.group.get(), "depth", Kind::kF32, {N, H, W}, {1, H, W}, 1);
  if (m.has_tip_mask)
    s.tip = h5::create_dataset(s.group.get(), "tip_mask", Kind::kU8, {N, H, W}, {1, H, W}, 1);
  if (m.has_tool_mask)
    s.tool = h5::create_dataset(s.group.get(), "tool_mask", Kind::kU8, {N, H, W}, {1, H, W}, 1);
  s.poses_ds = h5::create_dataset(s.group.get(), "T_base_ee", Kind::kF64, {N, 4, 4}, {}, 0);
  s.stamps_ds = h5::create_dataset(s.group.get(), "timestamps", Kind::kF64, {N}, {}, 0);
  h5::write_matrix(s.group.get(), "K", m.K);
  h5::write_matrix(s.group.get(), "T_ee_cam", m.T_ee_cam);
  if (!m.dist.empty()) {
    Handle D = h5::create_dataset(s.group.get(), "dist", Kind::kF64, {m.dist.size()}, {}, 0);
    h5::write_all(D.get(), Kind::kF64, m.dist.data());
  }
  s.pose_buf.assign(16 * N, 0.0);
  s.stamp_buf.assign(N, 0.0);
  s.written = 0;
  s.open = true;
}

void SequenceWriter::append(const Frame& f) {
  Impl& s = *impl_;
  if (!s.open) throw std::logic_error("SequenceWriter: append without begin_sequence");
  if (s.written >= s.meta.num_frames)
    s.fail("images",
           "more frames appended than announced (" + std::to_string(s.meta.num_frames) + ")");
  const int H = s.meta.height, W = s.meta.width;
  auto check = [&](const cv::Mat& m, int type, const char* field) {
    if (m.rows != H || m.cols != W || m.type() != type || !m.isContinuous())
      s.fail(field, "frame " + std::to_string(s.written) + " has wrong size/type");
  };
  check(f.image, CV_8UC3, "images");
  std::string why;
  if (!core::is_rigid(f.T_base_ee, 1e-6, &why))
    s.fail("T_base_ee", "frame " + std::to_string(s.written) + " is not a rigid transform: " + why);
  if (!std::isfinite(f.timestamp_s)) s.fail("timestamps", "non-finite timestamp");
  const hsize_t i = static_cast<hsize_t>(s.written);
  h5::write_rows(s.images.get(), Kind::kU8, i, 1, f.image.data);
  if (s.meta.has_depth) {
    check(f.depth, CV_32FC1, "depth");
    h5::write_rows(s.depth.get(), Kind::kF32, i, 1, f.depth.data);
  }
  if (s.meta.has_tip_mask) {
    check(f.tip_mask, CV_8UC1, "tip_mask");
    h5::write_rows(s.tip.get(), Kind::kU8, i, 1, f.tip_mask.data);
  }
  if (s.meta.has_tool_mask) {
    check(f.tool_mask, CV_8UC1, "tool_mask");
    h5::write_rows(s.tool.get(), Kind::kU8, i, 1, f.tool_mask.data);
  }
  mat_to_rowmajor(f.T_base_ee, &s.pose_buf[16 * i]);
  s.stamp_buf[i] = f.timestamp_s;
  ++s.written;
}

void SequenceWriter::end_sequence() {
  Impl& s = *impl_;
  if (!s.open) return;
  s.open = false;
  if (s.written != s.meta.num_frames)
    s.fail("images", "only " + std::to_string(s.written) + " of " +
                         std::to_string(s.meta.num_frames) + " frames appended");
  h5::write_all(s.poses_ds.get(), Kind::kF64, s.pose_buf.data());
  h5::write_all(s.stamps_ds.get(), Kind::kF64, s.stamp_buf.data());
  s.images.reset();
  s.depth.reset();
  s.tip.reset();
  s.tool.reset();
  s.poses_ds.reset();
  s.stamps_ds.reset();
  s.group.reset();
}

void SequenceWriter::close() {
  if (!impl_) return;
  if (impl_->open) end_sequence();
  impl_->sequences.reset();
  if (impl_->file.valid()) H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL);
  impl_->file.reset();
}

}  // namespace lapfov::data
