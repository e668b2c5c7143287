#pragma once
// Thin RAII over the HDF5 C API (private to the data layer).
#include <hdf5.h>

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapfov/core/enum_names.hpp"
#include "lapfov/data/errors.hpp"

namespace lapfov::data::h5 {

class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      closer_ = o.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = -1;
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

/// Silences HDF5's own error stack printing for the lifetime of the object (errors are reported
/// through DataError instead).
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

enum class Kind { kU8, kF32, kF64 };

inline const char* kind_name(Kind k) {
  static constexpr const char* kNames[] = {"uint8", "float32", "float64"};
  return core::enum_name(k, kNames);
}

inline hid_t native_type(Kind k) {
  switch (k) {
    case Kind::kU8:
      return H5T_NATIVE_UINT8;
    case Kind::kF32:
      return H5T_NATIVE_FLOAT;
    case Kind::kF64:
      return H5T_NATIVE_DOUBLE;
  }
  return -1;
}

/// Describes a dataset's stored type in words ("float64", "int32", ...).
std::string describe_type(hid_t type);
/// True when the stored type is exactly the expected kind (class, size and sign).
bool type_is(hid_t type, Kind k);

bool exists(hid_t loc, const std::string& name);
std::vector<hsize_t> dims(hid_t dset);

Handle open_dataset(hid_t loc, const std::string& name);
Handle create_dataset(hid_t loc, const std::string& name, Kind k, const std::vector<hsize_t>& dims,
                      const std::vector<hsize_t>& chunk, int deflate_level);

/// A chunked dataset of `dims` whose first dimension starts at 0 and grows without bound
/// (append_row); `chunk` must be given.
Handle create_growing_dataset(hid_t loc, const std::string& name, Kind k,
                              const std::vector<hsize_t>& dims, const std::vector<hsize_t>& chunk,
                              int deflate_level);
/// Sets the first dimension to row + 1 and writes `data` as row `row` (a retry after a failed
/// write overwrites the partial row instead of shifting the rows).
void put_row(hid_t dset, Kind k, hsize_t row, const void* data);
/// A new f64 dataset [rows, cols] holding M, row-major.
void write_matrix(hid_t loc, const std::string& name, const Eigen::MatrixXd& M);
/// Writes the whole dataset (sizes must match).
void write_all(hid_t dset, Kind k, const void* data);
/// Reads the whole dataset into `data` (sizes must match).
void read_all(hid_t dset, Kind k, void* data);
/// Empty when `dset` can be read safely, otherwise why not: contiguous or chunked (chunks no larger
/// than a fixed dimension, as libhdf5 creates them), storing at least what its first `rows` rows
/// need (without filters their bytes; with filters, their bytes over deflate's best ratio, 1032:1).
/// libhdf5 1.10 reads past its own buffers for data a file declares but does not store (an 8x8
/// float64 chunk stored in 18 bytes was read as 512) and allocates chunk by chunk for a shape
/// declared far beyond its data: a reader checks this before H5Dread (found by fuzz/).
std::string storage_problem(hid_t dset, hsize_t rows);
/// Reads/writes a slab [start0, start0+count0) along the first dimension, whole other dims.
void read_rows(hid_t dset, Kind k, hsize_t start0, hsize_t count0, void* data);
void write_rows(hid_t dset, Kind k, hsize_t start0, hsize_t count0, const void* data);

void write_string_attr(hid_t loc, const std::string& name, const std::string& value);
/// Longest fixed-size string attribute read_string_attr reads [bytes].
inline constexpr size_t kMaxStringAttrBytes = 1 << 20;
/// Empty string when absent, not one string, or declared longer than kMaxStringAttrBytes.
std::string read_string_attr(hid_t loc, const std::string& name);
void write_double_attr(hid_t loc, const std::string& name, double value);

}  // namespace lapfov::data::h5
