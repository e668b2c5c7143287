#include "lapfov/data/pose_import.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>

#include "lapfov/core/se3.hpp"
#include "lapfov/core/spelling.hpp"

namespace lapfov::data {

namespace {
std::string trim(const std::string& cell) {
  const auto b = cell.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return cell.substr(b, cell.find_last_not_of(" \t\r") + 1 - b);
}

std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

bool parse_numbers(const std::vector<std::string>& cells, std::vector<double>& out) {
  out.clear();
  for (const std::string& cell : cells) {
    if (cell.empty()) return false;
    char* end = nullptr;
    const double v = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0') return false;
    out.push_back(v);
  }
  return !out.empty();
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "'" : ", '") + n + "'";
  return s;
}

// Where each value of a row goes: the index of t (-1: none), x y z qx qy qz qw or the 16
// matrix entries (row-major).
struct Columns {
  int count = 0;
  int t = -1;
  bool matrix = false;
  std::vector<int> at;
};

std::vector<std::string> quaternion_names() {
  const std::vector<std::string> names = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  return names;
}

std::string matrix_name(int i) {
  return "T_base_ee_" + std::to_string(i / 4) + std::to_string(i % 4);
}

// The columns a header names; throws naming unknown, duplicated and missing ones.
Columns columns_from_header(const std::vector<std::string>& header, const std::string& where) {
  bool matrix = false;
  for (const std::string& h : header) matrix = matrix || h.rfind("T_base_ee_", 0) == 0;
  std::vector<std::string> expected = {"t"};
  if (matrix) {
    for (int i = 0; i < 16; ++i) expected.push_back(matrix_name(i));
  } else {
    expected = quaternion_names();
  }
  Columns c;
  c.count = static_cast<int>(header.size());
  c.matrix = matrix;
  c.at.assign(expected.size() - 1, -1);
  std::vector<std::string> unknown, duplicated, missing;
  for (int i = 0; i < c.count; ++i) {
    const auto it = std::find(expected.begin(), expected.end(), header[i]);
    if (it == expected.end()) {
      unknown.push_back(header[i]);
      continue;
    }
    const long k = it - expected.begin();
    int& slot = k == 0 ? c.t : c.at[k - 1];
    if (slot >= 0) duplicated.push_back(header[i]);
    slot = i;
  }
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const int slot = k == 0 ? c.t : c.at[k - 1];
    if (slot < 0 && !(k == 0 && matrix)) missing.push_back(expected[k]);
  }
  if (unknown.empty() && duplicated.empty() && missing.empty()) return c;
  std::string msg = where + "pose header:";
  if (!unknown.empty()) {
    msg += " unknown column" + std::string(unknown.size() > 1 ? "s " : " ") + quoted_list(unknown);
    const std::string best =
        core::closest_name(unknown.front(), missing.empty() ? expected : missing);
    if (!best.empty()) msg += " (did you mean '" + best + "'?)";
    msg += ";";
  }
  if (!duplicated.empty()) msg += " duplicated " + quoted_list(duplicated) + ";";
  if (!missing.empty()) msg += " missing " + quoted_list(missing) + ";";
  throw DataError(msg +
                  " the columns are t,x,y,z,qx,qy,qz,qw or [t,]T_base_ee_00..T_base_ee_33, in any "
                  "order");
}

// The default orders of a header-less file, told apart by the number of values.
Columns columns_without_header(std::size_t n, const std::string& where) {
  Columns c;
  c.count = static_cast<int>(n);
  if (n == 8) {
    c.t = 0;
    c.at = {1, 2, 3, 4, 5, 6, 7};
  } else if (n == 16 || n == 17) {
    c.matrix = true;
    c.t = n == 17 ? 0 : -1;
    for (int i = 0; i < 16; ++i) c.at.push_back(static_cast<int>(n) - 16 + i);
  } else {
    throw DataError(where + "expected 8 (t,x,y,z,qx,qy,qz,qw), 16 or 17 values, got " +
                    std::to_string(n));
  }
  return c;
}
}  // namespace

std::vector<TimedPose> read_pose_csv(const std::string& path, double default_dt_s) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open pose file");
  std::vector<TimedPose> poses;
  std::string line;
  std::vector<double> v;
  Columns cols;
  bool have_columns = false;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    const std::vector<std::string> cells = split_cells(line);
    const bool numeric = parse_numbers(cells, v);
    if (!have_columns) {
      have_columns = true;
      cols = numeric ? columns_without_header(v.size(), where) : columns_from_header(cells, where);
      if (!numeric) continue;
    }
    if (!numeric) throw DataError(where + "not a row of numbers");
    if (static_cast<int>(v.size()) != cols.count)
      throw DataError(where + "expected " + std::to_string(cols.count) + " values, got " +
                      std::to_string(v.size()));
    for (double x : v)
      if (!std::isfinite(x)) throw DataError(where + "non-finite value in pose");
    TimedPose p;
    p.t_s = cols.t >= 0 ? v[cols.t] : static_cast<double>(poses.size()) * default_dt_s;
    const auto& a = cols.at;
    if (!cols.matrix) {
      Eigen::Quaterniond q(v[a[6]], v[a[3]], v[a[4]], v[a[5]]);
      if (std::abs(q.norm() - 1.0) > 1e-3)
        throw DataError(where + "quaternion norm " + std::to_string(q.norm()) + " is not 1");
      q.normalize();
      p.T_base_ee = core::make_transform(q.toRotationMatrix(), {v[a[0]], v[a[1]], v[a[2]]});
    } else {
      for (int i = 0; i < 16; ++i) p.T_base_ee(i / 4, i % 4) = v[a[i]];
    }
    std::string why;
    if (!core::is_rigid(p.T_base_ee, 1e-4, &why))
      throw DataError(where + "pose is not a rigid transform: " + why);
    poses.push_back(p);
  }
  if (poses.empty()) throw DataError(path + ": no poses in file");
  return poses;
}

std::vector<FramePoint> read_point_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open point file");
  std::vector<FramePoint> pts;
  std::string line;
  std::vector<double> v;
  int col_frame = -1, col_x = -1, col_y = -1, lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    const std::vector<std::string> cells = split_cells(line);
    if (col_frame < 0) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
        int* c = cells[i] == "frame" ? &col_frame
                 : cells[i] == "x"   ? &col_x
                 : cells[i] == "y"   ? &col_y
                                     : nullptr;
        if (!c || *c >= 0)
          throw DataError(where + "header must be the columns frame,x,y (any order), got '" +
                          cells[i] + "'" + (c ? " twice" : ""));
        *c = i;
      }
      if (col_frame < 0 || col_x < 0 || col_y < 0)
        throw DataError(where + "header must name the columns frame, x and y");
      continue;
    }
    if (!parse_numbers(cells, v) || v.size() != 3)
      throw DataError(where + "expected 3 numbers (frame, x, y)");
    for (double x : v)
      if (!std::isfinite(x)) throw DataError(where + "non-finite value");
    const double f = v[col_frame];
    if (f < 0 || f != std::floor(f)) throw DataError(where + "frame must be an integer >= 0");
    pts.push_back({static_cast<long>(f), v[col_x], v[col_y]});
  }
  if (pts.empty()) throw DataError(path + ": no points in file");
  return pts;
}

namespace {
std::vector<double> flat_numbers(const YAML::Node& n, const std::string& where) {
  std::vector<double> out;
  try {
    if (n.IsSequence()) {
      for (const auto& e : n) {
        if (e.IsSequence())
          for (const auto& x : e) out.push_back(x.as<double>());
        else
          out.push_back(e.as<double>());
      }
    } else if (n.IsMap() && n["data"]) {  // OpenCV FileStorage style {rows, cols, data}
      for (const auto& x : n["data"]) out.push_back(x.as<double>());
    }
  } catch (const YAML::Exception&) {
    throw DataError(where + ": not a list of numbers");
  }
  for (double v : out)
    if (!std::isfinite(v)) throw DataError(where + ": non-finite value");
  return out;
}
}  // namespace

Calibration read_calibration_yaml(const std::string& path, bool require_T_ee_cam) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw DataError(path + ": cannot open calibration file");
  } catch (const YAML::Exception& e) {
    throw DataError(path + ": invalid YAML: " + e.what());
  }
  if (!root.IsMap()) throw DataError(path + ": the top level must be a map of K, T_ee_cam, ...");
  const std::vector<std::string> keys = {"K", "dist", "image_size", "T_ee_cam", "residuals"};
  for (const auto& kv : root) {
    if (!kv.first.IsScalar())
      throw DataError(path + ":" + std::to_string(kv.first.Mark().line + 1) +
                      ": a key must be a name (calibration keys: K, dist, image_size, T_ee_cam, "
                      "residuals)");
    const std::string key = kv.first.as<std::string>();
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      throw DataError(path + ":" + std::to_string(kv.first.Mark().line + 1) + ": unknown key '" +
                      key + "'; did you mean '" + core::closest_name(key, keys) +
                      "'? (calibration keys: K, dist, image_size, T_ee_cam, residuals)");
  }
  Calibration c;
  if (!root["K"]) throw DataError(path + ": K: missing");
  const auto k = flat_numbers(root["K"], path + ": K");
  if (k.size() != 9)
    throw DataError(path + ": K: expected 3x3 (9 values), got " + std::to_string(k.size()));
  for (int i = 0; i < 9; ++i) c.K(i / 3, i % 3) = k[i];
  if (!(c.K(0, 0) > 0) || !(c.K(1, 1) > 0) || c.K(2, 2) != 1.0)
    throw DataError(path + ": K: fx, fy must be positive and K(2,2) = 1");
  if (root["dist"]) c.dist = flat_numbers(root["dist"], path + ": dist");
  if (root["image_size"]) {
    const auto wh = flat_numbers(root["image_size"], path + ": image_size");
    if (wh.size() != 2 || !(wh[0] >= 1 && wh[1] >= 1) || wh[0] != std::floor(wh[0]) ||
        wh[1] != std::floor(wh[1]))
      throw DataError(path + ": image_size: expected [width, height] in whole pixels");
    c.image_width = static_cast<int>(wh[0]);
    c.image_height = static_cast<int>(wh[1]);
  }
  if (!root["T_ee_cam"]) {
    if (!require_T_ee_cam) return c;
    throw DataError(path + ": T_ee_cam: missing (hand-eye calibration)");
  }
  c.has_T_ee_cam = true;
  const auto x = flat_numbers(root["T_ee_cam"], path + ": T_ee_cam");
  if (x.size() != 16) throw DataError(path + ": T_ee_cam: expected 4x4 (16 values)");
  for (int i = 0; i < 16; ++i) c.T_ee_cam(i / 4, i % 4) = x[i];
  std::string why;
  if (!core::is_rigid(c.T_ee_cam, 1e-4, &why))
    throw DataError(path + ": T_ee_cam: not a rigid transform: " + why);
  return c;
}

std::vector<std::string> list_images(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw DataError(dir + ": not a directory");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
        ext == ".tiff")
      files.push_back(e.path().string());
  }
  if (files.empty()) throw DataError(dir + ": no images found");
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace lapfov::data
