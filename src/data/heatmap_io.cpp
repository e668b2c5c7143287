#include "lapfov/data/heatmap_io.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "h5util.hpp"

namespace lapfov::data {

namespace {

using h5::Handle;
using h5::Kind;

const char* kStatNames[] = {"frames_total", "frames_used", "detections",
                            "bridged",      "rejected",    "missed"};

long* stat_field(HeatmapStats& s, int i) {
  long* fields[] = {&s.frames_total, &s.frames_used, &s.detections,
                    &s.bridged,      &s.rejected,    &s.missed};
  return fields[i];
}

// Sizes a file may declare: a heatmap or histogram side, and the values of one dataset (the
// reader allocates what the file declares before reading it).
constexpr double kMaxSide = 1 << 16;
constexpr hsize_t kMaxValues = hsize_t{1} << 26;

// A numeric attribute holding one value; false when absent or of another shape or type (H5Aread
// would write every element of an array attribute into `out`).
bool read_double_attr(hid_t loc, const std::string& name, double* out) {
  h5::QuietErrors quiet;
  if (H5Aexists(loc, name.c_str()) <= 0) return false;
  Handle attr(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) return false;
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (H5Sget_simple_extent_npoints(space.get()) != 1 || (cls != H5T_FLOAT && cls != H5T_INTEGER))
    return false;
  return H5Aread(attr.get(), H5T_NATIVE_DOUBLE, out) >= 0;
}

void write_mat(hid_t file, const std::string& name, Kind k, const cv::Mat& m, int channels,
               const std::string& path) {
  std::vector<hsize_t> dims{static_cast<hsize_t>(m.rows), static_cast<hsize_t>(m.cols)};
  if (channels > 1) dims.push_back(static_cast<hsize_t>(channels));
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  try {
    Handle ds = h5::create_dataset(file, name, k, dims, dims, 4);
    h5::write_all(ds.get(), k, c.data);
  } catch (const std::exception& e) {
    throw DataError(path + ": /" + name + ": " + e.what());
  }
}

cv::Mat read_mat(hid_t file, const std::string& name, Kind k, int cv_type, size_t ndims,
                 const std::string& path) {
  Handle ds = h5::open_dataset(file, name);
  Handle type(H5Dget_type(ds.get()), H5Tclose);
  if (!h5::type_is(type.get(), k))
    throw DataError(path + ": /" + name + ": dtype is " + h5::describe_type(type.get()) +
                    ", expected " + h5::kind_name(k));
  const auto d = h5::dims(ds.get());
  if (d.size() != ndims)
    throw DataError(path + ": /" + name + ": has " + std::to_string(d.size()) +
                    " dimensions, expected " + std::to_string(ndims));
  if (d[0] == 0 || d[1] == 0) throw DataError(path + ": /" + name + ": is empty");
  const hsize_t channels = static_cast<hsize_t>(CV_MAT_CN(cv_type));
  if (ndims == 3 && d[2] != channels)
    throw DataError(path + ": /" + name + ": last dimension is " + std::to_string(d[2]) +
                    ", expected " + std::to_string(channels));
  if (d[0] > kMaxValues || d[1] > kMaxValues / d[0] / channels)
    throw DataError(path + ": /" + name + ": " + std::to_string(d[0]) + "x" + std::to_string(d[1]) +
                    " is larger than a heatmap file holds (" + std::to_string(kMaxValues) +
                    " values)");
  // The data must be in the file (every file the writer makes stores all of its data).
  const std::string problem = h5::storage_problem(ds.get(), d[0]);
  if (!problem.empty()) throw DataError(path + ": /" + name + ": " + problem);
  cv::Mat m(static_cast<int>(d[0]), static_cast<int>(d[1]), cv_type);
  try {
    h5::read_all(ds.get(), k, m.data);
  } catch (const std::exception& e) {
    throw DataError(path + ": /" + name + ": " + e.what());
  }
  return m;
}

void check_finite(const cv::Mat& m, const std::string& what) {
  if (!cv::checkRange(m, true)) throw DataError(what + ": contains NaN or infinite values");
}

}  // namespace

void write_heatmap_file(const std::string& path, const HeatmapFile& f) {
  if (!f.partial) {
    if (f.heatmap.empty() || f.heatmap.type() != CV_32FC1)
      throw DataError(path + ": /heatmap: a complete heatmap file needs a float32 heatmap");
    check_finite(f.heatmap, path + ": /heatmap");
    if (f.heatmap.cols != f.image_width || f.heatmap.rows != f.image_height)
      throw DataError(path + ": /heatmap: size does not match image_width x image_height");
  }
  if (f.tip_histogram.empty() || f.tip_histogram.type() != CV_64FC1)
    throw DataError(path + ": /tip_histogram: need a float64 histogram");
  if (!f.tip_points.empty() && (f.tip_points.type() != CV_64FC1 || f.tip_points.cols != 4))
    throw DataError(path + ": /tip_points: need float64 [N,4]");
  if (!f.representative_rgb.empty() && f.representative_rgb.type() != CV_8UC3)
    throw DataError(path + ": /representative_frame: need uint8 RGB");
  h5::QuietErrors quiet;
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw DataError(path + ": cannot create file");
  const hid_t root = file.get();
  h5::write_string_attr(root, "format", kHeatmapFormat);
  h5::write_double_attr(root, "partial", f.partial ? 1.0 : 0.0);
  h5::write_double_attr(root, "image_width", f.image_width);
  h5::write_double_attr(root, "image_height", f.image_height);
  HeatmapStats s = f.stats;
  for (int i = 0; i < 6; ++i)
    h5::write_double_attr(root, kStatNames[i], static_cast<double>(*stat_field(s, i)));
  h5::write_double_attr(root, "bandwidth_u", f.bandwidth_u);
  h5::write_double_attr(root, "bandwidth_v", f.bandwidth_v);
  std::string sources;
  for (const auto& src : f.sources) sources += src + "\n";
  h5::write_string_attr(root, "sources", sources);
  if (!f.partial) write_mat(root, "heatmap", Kind::kF32, f.heatmap, 1, path);
  write_mat(root, "tip_histogram", Kind::kF64, f.tip_histogram, 1, path);
  if (!f.tip_points.empty()) write_mat(root, "tip_points", Kind::kF64, f.tip_points, 1, path);
  if (!f.representative_rgb.empty())
    write_mat(root, "representative_frame", Kind::kU8, f.representative_rgb, 3, path);
}

HeatmapFile read_heatmap_file(const std::string& path) {
  if (!std::filesystem::exists(path)) throw DataError(path + ": no such file");
  h5::QuietErrors quiet;
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw DataError(path + ": not an HDF5 file");
  const hid_t root = file.get();
  const std::string format = h5::read_string_attr(root, "format");
  if (format != kHeatmapFormat)
    throw DataError(path + ": format attribute is '" + format + "', expected '" + kHeatmapFormat +
                    "'");
  HeatmapFile f;
  double v = 0.0;
  f.partial = read_double_attr(root, "partial", &v) && v != 0.0;
  if (!read_double_attr(root, "image_width", &v) || !(v >= 1.0 && v <= kMaxSide))
    throw DataError(path + ": attribute image_width missing or invalid");
  f.image_width = static_cast<int>(v);
  if (!read_double_attr(root, "image_height", &v) || !(v >= 1.0 && v <= kMaxSide))
    throw DataError(path + ": attribute image_height missing or invalid");
  f.image_height = static_cast<int>(v);
  for (int i = 0; i < 6; ++i) {
    if (!read_double_attr(root, kStatNames[i], &v)) continue;
    if (!(v >= 0.0 && v <= 0x1p53))  // a count: also keeps the conversion to long defined
      throw DataError(path + ": attribute " + kStatNames[i] + " is not a count");
    *stat_field(f.stats, i) = static_cast<long>(v);
  }
  read_double_attr(root, "bandwidth_u", &f.bandwidth_u);
  read_double_attr(root, "bandwidth_v", &f.bandwidth_v);
  std::istringstream src(h5::read_string_attr(root, "sources"));
  for (std::string line; std::getline(src, line);)
    if (!line.empty()) f.sources.push_back(line);

  const bool has_heatmap = h5::exists(root, "heatmap");
  if (!f.partial && !has_heatmap) throw DataError(path + ": /heatmap: missing");
  // A partial file holds the counts of part of a run; a density of its own would be the density
  // of that part alone, and a consumer (deploy) would take it for the whole run's (found by
  // fuzz_heatmap_h5_objects).
  if (f.partial && has_heatmap)
    throw DataError(path +
                    ": /heatmap: present in a partial file (attribute partial = 1); a "
                    "partial result holds counts only; build_heatmap --merge makes the density "
                    "of merged parts");
  if (has_heatmap) {
    f.heatmap = read_mat(root, "heatmap", Kind::kF32, CV_32FC1, 2, path);
    if (f.heatmap.cols != f.image_width || f.heatmap.rows != f.image_height)
      throw DataError(path + ": /heatmap: size " + std::to_string(f.heatmap.cols) + "x" +
                      std::to_string(f.heatmap.rows) + " does not match the image size attribute " +
                      std::to_string(f.image_width) + "x" + std::to_string(f.image_height));
    check_finite(f.heatmap, path + ": /heatmap");
    double mn = 0.0, mx = 0.0;
    cv::minMaxLoc(f.heatmap, &mn, &mx);
    if (mn < 0.0) throw DataError(path + ": /heatmap: has negative values");
    if (std::abs(mx - 1.0) > 1e-5)
      throw DataError(path + ": /heatmap: maximum is " + std::to_string(mx) + ", expected 1");
  }
  if (!h5::exists(root, "tip_histogram")) throw DataError(path + ": /tip_histogram: missing");
  f.tip_histogram = read_mat(root, "tip_histogram", Kind::kF64, CV_64FC1, 2, path);
  check_finite(f.tip_histogram, path + ": /tip_histogram");
  if (f.tip_histogram.rows != f.tip_histogram.cols)
    throw DataError(path + ": /tip_histogram: not square");
  double mn = 0.0;
  cv::minMaxLoc(f.tip_histogram, &mn, nullptr);
  if (mn < 0.0) throw DataError(path + ": /tip_histogram: negative counts");
  if (h5::exists(root, "tip_points")) {
    f.tip_points = read_mat(root, "tip_points", Kind::kF64, CV_64FC1, 2, path);
    if (f.tip_points.cols != 4) throw DataError(path + ": /tip_points: expected [N,4]");
  }
  if (h5::exists(root, "representative_frame"))
    f.representative_rgb = read_mat(root, "representative_frame", Kind::kU8, CV_8UC3, 3, path);
  return f;
}

cv::Mat read_heatmap(const std::string& path) {
  HeatmapFile f = read_heatmap_file(path);
  if (f.heatmap.empty())
    throw DataError(path + ": /heatmap: a partial result has no heatmap; merge it first");
  return f.heatmap;
}

}  // namespace lapfov::data
