#include "h5util.hpp"

#include <stdexcept>

namespace lapfov::data::h5 {

std::string describe_type(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER) {
    const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
    return std::string(is_signed ? "int" : "uint") + std::to_string(8 * size);
  }
  if (cls == H5T_FLOAT) return "float" + std::to_string(8 * size);
  if (cls == H5T_STRING) return "string";
  return "non-numeric";
}

bool type_is(hid_t type, Kind k) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  switch (k) {
    case Kind::kU8:
      return cls == H5T_INTEGER && size == 1 && H5Tget_sign(type) == H5T_SGN_NONE;
    case Kind::kF32:
      return cls == H5T_FLOAT && size == 4;
    case Kind::kF64:
      return cls == H5T_FLOAT && size == 8;
  }
  return false;
}

bool exists(hid_t loc, const std::string& name) {
  QuietErrors quiet;
  return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0;
}

std::vector<hsize_t> dims(hid_t dset) {
  Handle space(H5Dget_space(dset), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> d(rank > 0 ? rank : 0);
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
  return d;
}

Handle open_dataset(hid_t loc, const std::string& name) {
  QuietErrors quiet;
  return Handle(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
}

namespace {
Handle make_dataset(hid_t loc, const std::string& name, Kind k, const std::vector<hsize_t>& d,
                    const std::vector<hsize_t>& maxd, const std::vector<hsize_t>& chunk,
                    int deflate_level) {
  Handle space(H5Screate_simple(static_cast<int>(d.size()), d.data(), maxd.data()), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (!chunk.empty()) {
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
    if (deflate_level > 0) {
      H5Pset_shuffle(dcpl.get());
      H5Pset_deflate(dcpl.get(), static_cast<unsigned>(deflate_level));
    }
  }
  Handle ds(H5Dcreate2(loc, name.c_str(), native_type(k), space.get(), H5P_DEFAULT, dcpl.get(),
                       H5P_DEFAULT),
            H5Dclose);
  if (!ds.valid()) throw std::runtime_error("cannot create dataset '" + name + "'");
  return ds;
}
}  // namespace

Handle create_dataset(hid_t loc, const std::string& name, Kind k, const std::vector<hsize_t>& d,
                      const std::vector<hsize_t>& chunk, int deflate_level) {
  return make_dataset(loc, name, k, d, d, chunk, deflate_level);
}

Handle create_growing_dataset(hid_t loc, const std::string& name, Kind k,
                              const std::vector<hsize_t>& d, const std::vector<hsize_t>& chunk,
                              int deflate_level) {
  std::vector<hsize_t> start = d, maxd = d;
  start[0] = 0;
  maxd[0] = H5S_UNLIMITED;
  return make_dataset(loc, name, k, start, maxd, chunk, deflate_level);
}

void put_row(hid_t dset, Kind k, hsize_t row, const void* data) {
  std::vector<hsize_t> d = dims(dset);
  d[0] = row + 1;
  if (H5Dset_extent(dset, d.data()) < 0) throw std::runtime_error("HDF5 extend failed");
  write_rows(dset, k, row, 1, data);
}

void write_matrix(hid_t loc, const std::string& name, const Eigen::MatrixXd& M) {
  Handle ds =
      create_dataset(loc, name, Kind::kF64,
                     {static_cast<hsize_t>(M.rows()), static_cast<hsize_t>(M.cols())}, {}, 0);
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows = M;
  write_all(ds.get(), Kind::kF64, rows.data());
}

void write_all(hid_t dset, Kind k, const void* data) {
  if (H5Dwrite(dset, native_type(k), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw std::runtime_error("HDF5 write failed");
}

void read_all(hid_t dset, Kind k, void* data) {
  QuietErrors quiet;
  // Data that cannot be read is the file's fault: bad input (a std::runtime_error made the
  // sequence reader's metadata reads exit 1: found by fuzz/fuzz_sequence_h5.cpp).
  if (H5Dread(dset, native_type(k), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw DataError("HDF5 read failed (file truncated or corrupt?)");
}

std::string storage_problem(hid_t dset, hsize_t rows) {
  QuietErrors quiet;
  const std::vector<hsize_t> d = dims(dset);
  if (d.empty() || rows == 0) return {};
  Handle type(H5Dget_type(dset), H5Tclose);
  // In long double: a declared shape may overflow 64 bits (the callers bound theirs first).
  long double want = static_cast<long double>(H5Tget_size(type.get())) * rows;
  for (size_t i = 1; i < d.size(); ++i) want *= d[i];
  if (!(want < 0x1p62L)) return "a declared size beyond 2^62 bytes";
  const hsize_t bytes = static_cast<hsize_t>(want);
  Handle dcpl(H5Dget_create_plist(dset), H5Pclose);
  const H5D_layout_t layout = dcpl.valid() ? H5Pget_layout(dcpl.get()) : H5D_LAYOUT_ERROR;
  if (layout != H5D_CONTIGUOUS && layout != H5D_CHUNKED)
    return std::string(layout == H5D_COMPACT   ? "compact"
                       : layout == H5D_VIRTUAL ? "virtual"
                                               : "unreadable") +
           " layout (only contiguous and chunked data is read)";
  if (layout == H5D_CHUNKED) {
    // libhdf5 refuses to create a chunk larger than a fixed dimension; a file that declares one
    // is corrupt (an 8x8 dataset in chunks of 8x2818056 was read past the end of its buffer).
    std::vector<hsize_t> chunk(d.size()), maxd(d.size());
    Handle space(H5Dget_space(dset), H5Sclose);
    if (H5Pget_chunk(dcpl.get(), static_cast<int>(d.size()), chunk.data()) !=
            static_cast<int>(d.size()) ||
        H5Sget_simple_extent_dims(space.get(), nullptr, maxd.data()) < 0)
      return "unreadable chunk layout";
    for (size_t i = 0; i < d.size(); ++i)
      if (chunk[i] == 0 || (maxd[i] != H5S_UNLIMITED && chunk[i] > maxd[i]))
        return "chunk dimension " + std::to_string(i) + " is " + std::to_string(chunk[i]) +
               " for a dimension of at most " + std::to_string(maxd[i]);
  }
  const bool filtered = H5Pget_nfilters(dcpl.get()) > 0;
  const hsize_t least = filtered ? bytes / 1032 : bytes;
  const hsize_t stored = H5Dget_storage_size(dset);
  if (stored >= least) return {};
  std::string shape = "[";
  for (size_t i = 0; i < d.size(); ++i) shape += (i ? "," : "") + std::to_string(d[i]);
  return std::to_string(stored) + " bytes stored for the " + std::to_string(bytes) + " bytes of " +
         std::to_string(rows) + (rows == 1 ? " row" : " rows") + " of " + shape + "]" +
         (filtered ? " (compressed: beyond deflate's best ratio, 1032:1)" : "");
}

namespace {
void rows_io(hid_t dset, Kind k, hsize_t start0, hsize_t count0, void* rd, const void* wr) {
  QuietErrors quiet;
  std::vector<hsize_t> d = dims(dset);
  std::vector<hsize_t> start(d.size(), 0), count = d;
  start[0] = start0;
  count[0] = count0;
  Handle fspace(H5Dget_space(dset), H5Sclose);
  H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mspace(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose);
  herr_t st = rd ? H5Dread(dset, native_type(k), mspace.get(), fspace.get(), H5P_DEFAULT, rd)
                 : H5Dwrite(dset, native_type(k), mspace.get(), fspace.get(), H5P_DEFAULT, wr);
  if (st < 0 && rd) throw DataError("HDF5 read failed (file truncated or corrupt?)");
  if (st < 0) throw std::runtime_error("HDF5 write failed");
}
}  // namespace

void read_rows(hid_t dset, Kind k, hsize_t start0, hsize_t count0, void* data) {
  rows_io(dset, k, start0, count0, data, nullptr);
}
void write_rows(hid_t dset, Kind k, hsize_t start0, hsize_t count0, const void* data) {
  rows_io(dset, k, start0, count0, nullptr, data);
}

void write_string_attr(hid_t loc, const std::string& name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), value.size() + 1);
  H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  if (H5Aexists(loc, name.c_str()) > 0) H5Adelete(loc, name.c_str());
  Handle attr(H5Acreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  H5Awrite(attr.get(), type.get(), value.c_str());
}

std::string read_string_attr(hid_t loc, const std::string& name) {
  QuietErrors quiet;
  if (H5Aexists(loc, name.c_str()) <= 0) return {};
  Handle attr(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Aclose);
  Handle ftype(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(ftype.get()) != H5T_STRING) return {};
  // One string: an array of them would be read into one buffer (H5Aread fills every element).
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) return {};
  if (H5Tis_variable_str(ftype.get()) > 0) {
    char* s = nullptr;
    Handle mtype(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mtype.get(), H5T_VARIABLE);
    if (H5Aread(attr.get(), mtype.get(), &s) < 0 || !s) return {};
    std::string out(s);
    H5free_memory(s);
    return out;
  }
  // A fixed size the file declares is allocated before the read: the strings written here (a
  // format name, a list of sources) stay far below kMaxStringAttrBytes (found by fuzz_heatmap_h5:
  // a declared size of gigabytes).
  const size_t n = H5Tget_size(ftype.get());
  if (n == 0 || n > kMaxStringAttrBytes) return {};
  std::string buf(n, '\0');
  Handle mtype(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mtype.get(), n);
  H5Aread(attr.get(), mtype.get(), buf.data());
  buf.resize(buf.find('\0') == std::string::npos ? n : buf.find('\0'));
  return buf;
}

void write_double_attr(hid_t loc, const std::string& name, double value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  if (H5Aexists(loc, name.c_str()) > 0) H5Adelete(loc, name.c_str());
  Handle attr(
      H5Acreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose);
  H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value);
}

}  // namespace lapfov::data::h5
