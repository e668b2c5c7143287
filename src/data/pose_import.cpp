#include "lapfov/data/pose_import.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>

#include "lapfov/core/se3.hpp"

namespace lapfov::data {

namespace {
bool parse_numbers(const std::string& line, std::vector<double>& out) {
  out.clear();
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    cell.erase(0, cell.find_first_not_of(" \t\r"));
    cell.erase(cell.find_last_not_of(" \t\r") + 1);
    if (cell.empty()) return false;
    char* end = nullptr;
    const double v = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0') return false;
    out.push_back(v);
  }
  return !out.empty();
}
}  // namespace

std::vector<TimedPose> read_pose_csv(const std::string& path, double default_dt_s) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open pose file");
  std::vector<TimedPose> poses;
  std::string line;
  std::vector<double> v;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (!parse_numbers(line, v)) {
      if (poses.empty() && lineno == 1) continue;  // header row
      throw DataError(where + "not a row of numbers");
    }
    for (double x : v)
      if (!std::isfinite(x)) throw DataError(where + "non-finite value in pose");
    TimedPose p;
    if (v.size() == 8) {
      p.t_s = v[0];
      Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1.0) > 1e-3)
        throw DataError(where + "quaternion norm " + std::to_string(q.norm()) + " is not 1");
      q.normalize();
      p.T_base_ee = core::make_transform(q.toRotationMatrix(), {v[1], v[2], v[3]});
    } else if (v.size() == 16 || v.size() == 17) {
      const size_t o = v.size() == 17 ? 1 : 0;
      p.t_s = o ? v[0] : static_cast<double>(poses.size()) * default_dt_s;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) p.T_base_ee(r, c) = v[o + 4 * r + c];
    } else {
      throw DataError(where + "expected 8 (t,x,y,z,qx,qy,qz,qw), 16 or 17 values, got " +
                      std::to_string(v.size()));
    }
    std::string why;
    if (!core::is_rigid(p.T_base_ee, 1e-4, &why))
      throw DataError(where + "pose is not a rigid transform: " + why);
    poses.push_back(p);
  }
  if (poses.empty()) throw DataError(path + ": no poses in file");
  return poses;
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

Calibration read_calibration_yaml(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw DataError(path + ": cannot open calibration file");
  } catch (const YAML::Exception& e) {
    throw DataError(path + ": invalid YAML: " + e.what());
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
  if (!root["T_ee_cam"]) throw DataError(path + ": T_ee_cam: missing (hand-eye calibration)");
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
