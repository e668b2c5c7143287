#pragma once
// Structure-aware input for the HDF5 readers. A `*_h5_objects` fuzz target reads its bytes as a
// list of HDF5 objects (groups, datasets, attributes: any names, types, byte orders, shapes,
// layouts and values) that libhdf5 writes into a well-formed file, which the reader then opens.
// Mutating an HDF5 file's bytes mostly exercises libhdf5's own decoder, and finds its bugs
// (fuzz/known_hdf5/); this form reaches everything our readers do with the files libhdf5 can
// write, which is what another program's output, an old version's or a hand-edited file is.
//
// The input, read front to back (missing bytes read as 0; an op libhdf5 refuses is skipped):
//   op       u8: 0 group, 1 dataset, 2 attribute (mod 3)
//   path     u8 count (1 + mod 4) components, each u8: < kNames size a name of the vocabulary,
//            else u8 length (mod 17) and that many raw bytes
//   group:     path
//   dataset:   path, type, shape, layout, values
//   attribute: path of the object (created as a group when absent), one name component, type,
//              shape (rank mod 2), values
//   type     u8: low nibble kU8..kStrVlen (mod 12), bit 4 big-endian in the file; fixed strings
//            then u8 size (1 + mod 64)
//   shape    u8 rank (mod 5), then per dimension u8 (255: then u32 little-endian, mod 2^31)
//   layout   u8 (datasets): 0 contiguous, 1 chunked, 2 chunked + shuffle + deflate, 3 compact,
//            bit 2 an unlimited first dimension (chunked); chunked then u8 per dimension
//            (1 + mod the dimension)
//            (more than kMaxChunks chunks: contiguous instead, so that no input is slow)
//   values   u8 fill: 0 the next element-size bytes per element, 1 nothing written (declared,
//            not stored), 2 zeros, 3 ones, 4 NaN, 5 +Inf, 6 1e300, 7 0, 1, 2, ... (mod 8);
//            strings take a u8 per element: < kStrings size a string of the vocabulary, else
//            u8 length (mod 65) and raw bytes. An object of more than kMaxElements elements, or
//            more than the file has left of kMaxFileElements, has only its fill byte read and
//            nothing written (declared, not stored).
// At most kMaxOps ops a file. encode_file() writes an existing file in this form
// (fuzz/make_seeds.sh: the seeds are the project's own files); write_file() of that gives back
// what the form describes: names, types and byte orders, shapes, the first dimension's
// unlimited flag, layout (contiguous, chunked with or without shuffle + deflate, compact), chunk
// sizes and values. Other filters, other maximum dimensions and string padding are not kept.
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "h5util.hpp"

namespace lapfov::fuzz::h5obj {

/// The names both file formats use (docs/formats.md), so that mutation meets them often.
// clang-format off
inline constexpr const char* kNames[] = {
    "sequences", "seq000", "images", "depth", "tip_mask", "tool_mask", "T_base_ee",
    "timestamps", "K", "T_ee_cam", "dist", "format", "heatmap", "tip_histogram", "tip_points",
    "sources", "representative_frame", "image_width", "image_height", "bandwidth_u",
    "bandwidth_v", "frames_total", "frames_used", "detections", "missed", "rejected", "bridged",
    "partial"};
// clang-format on
inline constexpr std::size_t kNumNames = sizeof(kNames) / sizeof(kNames[0]);
inline constexpr const char* kStrings[] = {"lapfov.sequence/1", "lapfov.heatmap/1", "",
                                           "a.mp4\nb.mp4\n"};
inline constexpr std::size_t kNumStrings = sizeof(kStrings) / sizeof(kStrings[0]);

enum class Op : std::uint8_t { kGroup, kDataset, kAttribute };
inline constexpr int kNumOps = 3;
enum class Type : std::uint8_t {
  kU8,
  kI8,
  kU16,
  kI16,
  kU32,
  kI32,
  kU64,
  kI64,
  kF32,
  kF64,
  kStrFixed,
  kStrVlen
};
inline constexpr int kNumTypes = 12;
inline constexpr std::uint8_t kBigEndian = 0x10;
enum class Fill : std::uint8_t { kBytes, kNone, kZero, kOne, kNaN, kInf, kHuge, kRamp };
inline constexpr int kNumFills = 8;
inline constexpr std::uint8_t kUnlimited = 0x04;
inline constexpr std::size_t kMaxOps = 256;
inline constexpr std::uint64_t kMaxElements = 1u << 17;      // written an object; declared: any
inline constexpr std::uint64_t kMaxFileElements = 1u << 19;  // written a file
inline constexpr std::uint64_t kMaxChunks = 4096;            // a chunked dataset
inline constexpr std::size_t kMaxRawName = 16;
inline constexpr std::size_t kMaxRawString = 64;

/// Reads the input front to back; past its end every byte is 0.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  bool done() const { return i_ >= n_; }
  std::uint8_t u8() { return i_ < n_ ? p_[i_++] : 0; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(u8()) << (8 * k);
    return v;
  }
  void bytes(void* out, std::size_t n) {
    if (n == 0) return;
    auto* o = static_cast<std::uint8_t*>(out);
    const std::size_t have = i_ < n_ ? std::min(n, n_ - i_) : 0;
    if (have) std::memcpy(o, p_ + i_, have);
    std::memset(o + have, 0, n - have);
    i_ += have;
  }
  std::string raw(std::size_t max_len) {
    std::string s(u8() % (max_len + 1), '\0');
    bytes(s.data(), s.size());
    return s;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_, i_ = 0;
};

/// Appends to an input; the inverse of Reader for encode_file().
struct Writer {
  std::vector<std::uint8_t> out;
  void u8(std::uint8_t v) { out.push_back(v); }
  void u32(std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void bytes(const void* p, std::size_t n) {
    if (n == 0) return;
    const auto* b = static_cast<const std::uint8_t*>(p);
    out.insert(out.end(), b, b + n);
  }
  void raw(const std::string& s) {
    u8(static_cast<std::uint8_t>(s.size()));
    bytes(s.data(), s.size());
  }
};

// The data layer's RAII over the C API (src/data/h5util.hpp, a private header: the harness is
// the data layer's own test code).
using Id = data::h5::Handle;
using Quiet = data::h5::QuietErrors;

inline std::string read_component(Reader& r) {
  const std::uint8_t b = r.u8();
  if (b < kNumNames) return kNames[b];
  return r.raw(kMaxRawName);
}

inline std::string read_path(Reader& r) {
  const int n = 1 + r.u8() % 4;
  std::string path;
  for (int i = 0; i < n; ++i) path += "/" + read_component(r);
  return path;
}

inline void write_component(Writer& w, const std::string& c) {
  for (std::size_t i = 0; i < kNumNames; ++i)
    if (c == kNames[i]) return w.u8(static_cast<std::uint8_t>(i));
  w.u8(255);
  w.raw(c);
}

/// `path` "/a/b": at most 4 components, each at most kMaxRawName bytes (or a vocabulary name).
inline bool write_path(Writer& w, const std::string& path) {
  std::vector<std::string> parts;
  for (std::size_t i = 1; i <= path.size();) {
    const std::size_t j = std::min(path.find('/', i), path.size());
    parts.push_back(path.substr(i, j - i));
    i = j + 1;
  }
  if (parts.empty() || parts.size() > 4) return false;
  for (const std::string& p : parts)
    if (p.size() > kMaxRawName &&
        std::find_if(std::begin(kNames), std::end(kNames), [&](const char* k) { return p == k; }) ==
            std::end(kNames))
      return false;
  w.u8(static_cast<std::uint8_t>(parts.size() - 1));
  for (const std::string& p : parts) write_component(w, p);
  return true;
}

/// The file type for a type byte (fixed strings read their size too); the caller closes it.
inline hid_t read_type(Reader& r) {
  const std::uint8_t b = r.u8();
  const Type t = static_cast<Type>((b & 0x0f) % kNumTypes);
  const bool be = (b & kBigEndian) != 0;
  if (t == Type::kStrFixed || t == Type::kStrVlen) {
    const hid_t s = H5Tcopy(H5T_C_S1);
    if (t == Type::kStrVlen) {
      H5Tset_size(s, H5T_VARIABLE);
    } else {
      H5Tset_size(s, 1 + r.u8() % 64);
    }
    return s;
  }
  static const hid_t le[] = {H5T_STD_U8LE,   H5T_STD_I8LE,  H5T_STD_U16LE, H5T_STD_I16LE,
                             H5T_STD_U32LE,  H5T_STD_I32LE, H5T_STD_U64LE, H5T_STD_I64LE,
                             H5T_IEEE_F32LE, H5T_IEEE_F64LE};
  static const hid_t bige[] = {H5T_STD_U8BE,   H5T_STD_I8BE,  H5T_STD_U16BE, H5T_STD_I16BE,
                               H5T_STD_U32BE,  H5T_STD_I32BE, H5T_STD_U64BE, H5T_STD_I64BE,
                               H5T_IEEE_F32BE, H5T_IEEE_F64BE};
  return H5Tcopy((be ? bige : le)[static_cast<int>(t)]);
}

/// Writes a type byte for a file type, false for a type this form has no code for.
inline bool write_type(Writer& w, hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::size_t size = H5Tget_size(type);
  const bool be = (cls == H5T_INTEGER || cls == H5T_FLOAT) && H5Tget_order(type) == H5T_ORDER_BE;
  int t = -1;
  if (cls == H5T_INTEGER) {
    const bool sgn = H5Tget_sign(type) == H5T_SGN_2;
    const int by_size = size == 1 ? 0 : size == 2 ? 2 : size == 4 ? 4 : size == 8 ? 6 : -1;
    if (by_size >= 0) t = by_size + (sgn ? 1 : 0);
  } else if (cls == H5T_FLOAT) {
    t = size == 4 ? 8 : size == 8 ? 9 : -1;
  } else if (cls == H5T_STRING) {
    if (H5Tis_variable_str(type) > 0) {
      t = 11;
    } else if (size >= 1 && size <= 64) {
      w.u8(10);
      w.u8(static_cast<std::uint8_t>(size - 1));
      return true;
    }
  }
  if (t < 0) return false;
  w.u8(static_cast<std::uint8_t>(t | (be ? kBigEndian : 0)));
  return true;
}

inline std::vector<hsize_t> read_shape(Reader& r, int max_rank) {
  std::vector<hsize_t> d(r.u8() % (max_rank + 1));
  for (hsize_t& v : d) {
    const std::uint8_t b = r.u8();
    v = b == 255 ? r.u32() % (1u << 31) : b;
  }
  return d;
}

/// False (nothing written) for a dimension this form cannot hold (2^31 or more).
inline bool write_shape(Writer& w, const std::vector<hsize_t>& d) {
  for (const hsize_t v : d)
    if (v >= (hsize_t{1} << 31)) return false;
  w.u8(static_cast<std::uint8_t>(d.size()));
  for (const hsize_t v : d) {
    if (v < 255) {
      w.u8(static_cast<std::uint8_t>(v));
    } else {
      w.u8(255);
      w.u32(static_cast<std::uint32_t>(v));
    }
  }
  return true;
}

inline std::uint64_t element_count(const std::vector<hsize_t>& d) {
  std::uint64_t n = 1;
  for (const hsize_t v : d) {
    if (v != 0 && n > std::numeric_limits<std::uint64_t>::max() / v) return ~0ull;
    n *= v;
  }
  return n;
}

/// Reads a value block for `n` elements of `type` and writes it with `write(memtype, buffer)`
/// (which checks that its object was created: the bytes are read either way, so that the ops
/// after a refused one read what the input meant). Nothing for Fill::kNone, more than
/// kMaxElements elements, or more than the file's remaining `budget`.
template <typename WriteFn>
void read_values(Reader& r, hid_t type, std::uint64_t n, std::uint64_t* budget, WriteFn write) {
  const Fill fill = static_cast<Fill>(r.u8() % kNumFills);
  if (fill == Fill::kNone || n > kMaxElements || n > *budget) return;
  *budget -= n;
  const std::size_t count = static_cast<std::size_t>(n);
  if (H5Tget_class(type) == H5T_STRING) {
    std::vector<std::string> s(count);
    for (std::string& v : s) {
      const std::uint8_t b = r.u8();
      v = b < kNumStrings ? kStrings[b] : r.raw(kMaxRawString);
    }
    if (H5Tis_variable_str(type) > 0) {
      std::vector<const char*> ptr(count);
      for (std::size_t i = 0; i < count; ++i) ptr[i] = s[i].c_str();
      write(type, static_cast<const void*>(ptr.data()));
    } else {
      const std::size_t size = H5Tget_size(type);
      std::vector<char> buf(count * size, '\0');
      for (std::size_t i = 0; i < count; ++i)
        std::memcpy(&buf[i * size], s[i].data(), std::min(size, s[i].size()));
      write(type, static_cast<const void*>(buf.data()));
    }
    return;
  }
  const std::size_t size = H5Tget_size(type);
  std::vector<std::uint8_t> buf(count * size);
  if (fill == Fill::kBytes) {
    r.bytes(buf.data(), buf.size());
    write(type, static_cast<const void*>(buf.data()));
    return;
  }
  // Values given as numbers: written as doubles, converted by libhdf5 to the file type.
  std::vector<double> v(count);
  for (std::size_t i = 0; i < count; ++i) {
    switch (fill) {
      case Fill::kZero:
        v[i] = 0.0;
        break;
      case Fill::kOne:
        v[i] = 1.0;
        break;
      case Fill::kNaN:
        v[i] = std::numeric_limits<double>::quiet_NaN();
        break;
      case Fill::kInf:
        v[i] = std::numeric_limits<double>::infinity();
        break;
      case Fill::kHuge:
        v[i] = 1e300;
        break;
      default:
        v[i] = static_cast<double>(i);
        break;
    }
  }
  write(H5T_NATIVE_DOUBLE, static_cast<const void*>(v.data()));
}

/// Creates (truncates) `path` and writes the objects the input describes. Aborts only when the
/// file itself cannot be created (a fuzzing set-up problem, not an input's).
inline void write_file(const std::uint8_t* data, std::size_t size, const std::string& path) {
  Quiet quiet;
  Id file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) {
    std::fprintf(stderr, "fuzz: cannot create %s\n", path.c_str());
    std::abort();
  }
  Id lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Reader r(data, size);
  std::uint64_t budget = kMaxFileElements;
  for (std::size_t op_i = 0; op_i < kMaxOps && !r.done(); ++op_i) {
    const Op op = static_cast<Op>(r.u8() % kNumOps);
    const std::string where = read_path(r);
    if (op == Op::kGroup) {
      Id g(H5Gcreate2(file.get(), where.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
      continue;
    }
    if (op == Op::kAttribute) {
      const std::string name = read_component(r);
      Id type(read_type(r), H5Tclose);
      const std::vector<hsize_t> d = read_shape(r, 1);
      Id space(d.empty() ? H5Screate(H5S_SCALAR)
                         : H5Screate_simple(static_cast<int>(d.size()), d.data(), nullptr),
               H5Sclose);
      if (H5Lexists(file.get(), where.c_str(), H5P_DEFAULT) <= 0) {
        Id g(H5Gcreate2(file.get(), where.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
      }
      Id obj(H5Oopen(file.get(), where.c_str(), H5P_DEFAULT), H5Oclose);
      const bool can =
          obj.valid() && type.valid() && space.valid() && H5Aexists(obj.get(), name.c_str()) == 0;
      Id attr(can ? H5Acreate2(obj.get(), name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                               H5P_DEFAULT)
                  : -1,
              H5Aclose);
      read_values(r, type.get(), element_count(d), &budget, [&](hid_t mem, const void* buf) {
        if (attr.valid()) H5Awrite(attr.get(), mem, buf);
      });
      continue;
    }
    Id type(read_type(r), H5Tclose);
    const std::vector<hsize_t> d = read_shape(r, 4);
    const std::uint8_t layout = r.u8();
    Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    std::vector<hsize_t> maxd = d;
    const int kind = layout & 0x03;
    if (kind == 1 || kind == 2) {
      std::vector<hsize_t> chunk(d.size());
      std::uint64_t chunks = 1;
      for (std::size_t i = 0; i < d.size(); ++i) {
        chunk[i] = 1 + r.u8() % std::max<hsize_t>(1, d[i]);
        chunks =
            std::min<std::uint64_t>(chunks * ((d[i] + chunk[i] - 1) / chunk[i]), kMaxChunks + 1);
      }
      if (!d.empty() && chunks <= kMaxChunks) {
        H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
        if (layout & kUnlimited) maxd[0] = H5S_UNLIMITED;
      }
      if (kind == 2) {
        H5Pset_shuffle(dcpl.get());
        H5Pset_deflate(dcpl.get(), 4);
      }
    } else if (kind == 3) {
      H5Pset_layout(dcpl.get(), H5D_COMPACT);
    }
    Id space(d.empty() ? H5Screate(H5S_SCALAR)
                       : H5Screate_simple(static_cast<int>(d.size()), d.data(), maxd.data()),
             H5Sclose);
    Id ds(type.valid() && space.valid()
              ? H5Dcreate2(file.get(), where.c_str(), type.get(), space.get(), lcpl.get(),
                           dcpl.get(), H5P_DEFAULT)
              : -1,
          H5Dclose);
    read_values(r, type.get(), element_count(d), &budget, [&](hid_t mem, const void* buf) {
      if (ds.valid()) H5Dwrite(ds.get(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
    });
  }
}

namespace detail {

inline bool write_values(Writer& w, hid_t obj, hid_t type, hid_t space, bool is_attr) {
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0 || static_cast<std::uint64_t>(n) > kMaxElements) return false;
  w.u8(static_cast<std::uint8_t>(Fill::kBytes));
  const std::size_t count = static_cast<std::size_t>(n);
  if (H5Tget_class(type) == H5T_STRING) {
    const bool vlen = H5Tis_variable_str(type) > 0;
    const std::size_t size = vlen ? sizeof(char*) : H5Tget_size(type);
    std::vector<char> buf(count * size, '\0');
    Id mem(H5Tcopy(type), H5Tclose);
    const herr_t st = is_attr ? H5Aread(obj, mem.get(), buf.data())
                              : H5Dread(obj, mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
    if (st < 0) return false;
    for (std::size_t i = 0; i < count; ++i) {
      std::string s;
      if (vlen) {
        char* p = nullptr;
        std::memcpy(&p, &buf[i * size], sizeof p);
        s = p ? p : "";
      } else {
        s.assign(&buf[i * size], size);
        s.resize(std::min(s.find('\0'), s.size()));
      }
      if (s.size() > kMaxRawString) {
        if (vlen) H5Dvlen_reclaim(mem.get(), space, H5P_DEFAULT, buf.data());
        return false;
      }
      const auto* hit = std::find_if(std::begin(kStrings), std::end(kStrings),
                                     [&](const char* k) { return s == k; });
      if (hit != std::end(kStrings)) {
        w.u8(static_cast<std::uint8_t>(hit - std::begin(kStrings)));
      } else {
        w.u8(255);
        w.raw(s);
      }
    }
    if (vlen) H5Dvlen_reclaim(mem.get(), space, H5P_DEFAULT, buf.data());
    return true;
  }
  // Numbers: the bytes in the file's own type (its byte order), as write_file() reads them.
  std::vector<std::uint8_t> buf(count * H5Tget_size(type));
  const herr_t st = is_attr ? H5Aread(obj, type, buf.data())
                            : H5Dread(obj, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
  if (st < 0) return false;
  w.bytes(buf.data(), buf.size());
  return true;
}

struct VisitState {
  Writer* w;
  int skipped = 0;
};

inline bool is_name(const std::string& s) {
  return std::find_if(std::begin(kNames), std::end(kNames),
                      [&](const char* k) { return s == k; }) != std::end(kNames);
}

// The attribute ops of one object (path "" for the root group), in name order.
inline void encode_attributes(VisitState* vs, hid_t obj, const std::string& path) {
  H5O_info_t info;
  if (H5Oget_info2(obj, &info, H5O_INFO_NUM_ATTRS) < 0) return;
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    Id attr(H5Aopen_by_idx(obj, ".", H5_INDEX_NAME, H5_ITER_INC, i, H5P_DEFAULT, H5P_DEFAULT),
            H5Aclose);
    char name[256] = {};
    if (!attr.valid() || H5Aget_name(attr.get(), sizeof name, name) < 0) {
      ++vs->skipped;
      continue;
    }
    Id type(H5Aget_type(attr.get()), H5Tclose);
    Id space(H5Aget_space(attr.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    std::vector<hsize_t> d(rank > 0 ? rank : 0);
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
    Writer one;
    one.u8(static_cast<std::uint8_t>(Op::kAttribute));
    const bool ok = (std::strlen(name) <= kMaxRawName || is_name(name)) && rank >= 0 && rank <= 1 &&
                    write_path(one, path.empty() ? "/" : path) &&
                    (write_component(one, name), write_type(one, type.get())) &&
                    write_shape(one, d) &&
                    write_values(one, attr.get(), type.get(), space.get(), true);
    if (!ok) {
      ++vs->skipped;
      continue;
    }
    vs->w->bytes(one.out.data(), one.out.size());
  }
}

inline herr_t visit_object(hid_t root, const char* name, const H5O_info_t* info, void* op_data) {
  auto* vs = static_cast<VisitState*>(op_data);
  const std::string path = std::string("/") + name;
  if (std::strcmp(name, ".") == 0) {  // the root group: its attributes only
    Id g(H5Oopen(root, ".", H5P_DEFAULT), H5Oclose);
    encode_attributes(vs, g.get(), "");
    return 0;
  }
  Writer one;
  if (info->type == H5O_TYPE_GROUP) {
    one.u8(static_cast<std::uint8_t>(Op::kGroup));
    if (!write_path(one, path)) return ++vs->skipped, 0;
  } else if (info->type == H5O_TYPE_DATASET) {
    Id ds(H5Dopen2(root, name, H5P_DEFAULT), H5Dclose);
    Id type(H5Dget_type(ds.get()), H5Tclose);
    Id space(H5Dget_space(ds.get()), H5Sclose);
    Id dcpl(H5Dget_create_plist(ds.get()), H5Pclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0 || rank > 4) return ++vs->skipped, 0;
    std::vector<hsize_t> d(rank), maxd(rank);
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), d.data(), maxd.data());
    one.u8(static_cast<std::uint8_t>(Op::kDataset));
    if (!write_path(one, path) || !write_type(one, type.get()) || !write_shape(one, d))
      return ++vs->skipped, 0;
    const H5D_layout_t layout = H5Pget_layout(dcpl.get());
    if (layout != H5D_CHUNKED && layout != H5D_CONTIGUOUS && layout != H5D_COMPACT)
      return ++vs->skipped, 0;
    if (layout == H5D_CHUNKED) {
      bool deflate = false;
      for (int f = 0; f < H5Pget_nfilters(dcpl.get()); ++f) {
        unsigned flags = 0;
        std::size_t nelem = 0;
        unsigned cd[8];
        if (H5Pget_filter2(dcpl.get(), static_cast<unsigned>(f), &flags, &nelem, cd, 0, nullptr,
                           nullptr) == H5Z_FILTER_DEFLATE)
          deflate = true;
      }
      const bool unlimited = rank > 0 && maxd[0] == H5S_UNLIMITED;
      one.u8(static_cast<std::uint8_t>((deflate ? 2 : 1) | (unlimited ? kUnlimited : 0)));
      std::vector<hsize_t> chunk(rank);
      H5Pget_chunk(dcpl.get(), rank, chunk.data());
      std::uint64_t chunks = 1;
      for (int i = 0; i < rank; ++i) {
        // write_file() reads a chunk side as 1 + byte mod the dimension (1 for an empty one).
        if (chunk[i] < 1 || chunk[i] > 256 || (d[i] > 0 ? chunk[i] > d[i] : chunk[i] != 1))
          return ++vs->skipped, 0;
        chunks = std::min<std::uint64_t>(chunks * (d[i] > 0 ? (d[i] + chunk[i] - 1) / chunk[i] : 1),
                                         kMaxChunks + 1);
        one.u8(static_cast<std::uint8_t>(chunk[i] - 1));
      }
      if (chunks > kMaxChunks) return ++vs->skipped, 0;
    } else {
      one.u8(layout == H5D_COMPACT ? 3 : 0);
    }
    if (!write_values(one, ds.get(), type.get(), space.get(), false)) return ++vs->skipped, 0;
  } else {
    return ++vs->skipped, 0;
  }
  vs->w->bytes(one.out.data(), one.out.size());
  Id obj(H5Oopen(root, name, H5P_DEFAULT), H5Oclose);
  encode_attributes(vs, obj.get(), path);
  return 0;
}

}  // namespace detail

/// An existing HDF5 file in the form write_file() reads: groups, datasets and attributes in name
/// order. Returns false when the file cannot be read; `skipped` counts the objects this form has
/// no code for (other types, ranks above 4, chunks above 256 a side, more than kMaxElements).
inline bool encode_file(const std::string& path, std::vector<std::uint8_t>* out, int* skipped) {
  Quiet quiet;
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) return false;
  Writer w;
  detail::VisitState vs{&w};
  if (H5Ovisit2(file.get(), H5_INDEX_NAME, H5_ITER_INC, detail::visit_object, &vs, H5O_INFO_BASIC) <
      0)
    return false;
  *out = std::move(w.out);
  *skipped = vs.skipped;
  return true;
}

}  // namespace lapfov::fuzz::h5obj
