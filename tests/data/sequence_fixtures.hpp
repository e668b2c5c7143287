#pragma once
// Test fixtures shared by the data-layer and tool tests: a small valid sequence file and a way to
// corrupt one field of it.
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "common/scratch.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/sequence.hpp"

namespace lapfov::testing {
namespace fs = std::filesystem;
using namespace lapfov;

inline fs::path tmp_dir() {
  fs::path p = lapfov::testing::process_temp_dir() / "lapfov_test_data";
  fs::create_directories(p);
  return p;
}

inline data::SequenceMeta small_meta(const std::string& name, int n = 4) {
  data::SequenceMeta m;
  m.name = name;
  m.num_frames = n;
  m.height = 6;
  m.width = 8;
  m.K << 10, 0, 4, 0, 11, 3, 0, 0, 1;
  m.T_ee_cam = core::make_transform(core::exp_so3({0.1, 0.2, 0.3}), {0.01, 0.02, 0.03});
  m.dist = {0.1, -0.01, 0.0, 0.0, 0.0};
  m.has_depth = m.has_tip_mask = m.has_tool_mask = true;
  return m;
}

inline data::Frame make_frame(int i, int h, int w, std::mt19937& rng) {
  data::Frame f;
  f.image.create(h, w, CV_8UC3);
  cv::randu(f.image, 0, 255);
  f.depth.create(h, w, CV_32FC1);
  cv::randu(f.depth, 0.04f, 0.16f);
  f.tip_mask = cv::Mat::zeros(h, w, CV_8UC1);
  f.tip_mask.at<uint8_t>(i % h, i % w) = 255;
  f.tool_mask = cv::Mat::zeros(h, w, CV_8UC1);
  f.tool_mask.row(1).setTo(255);
  std::normal_distribution<double> n;
  core::Vec6 xi;
  for (int k = 0; k < 6; ++k) xi(k) = n(rng);
  f.T_base_ee = core::exp_se3(xi);
  f.timestamp_s = 0.1 * i;
  return f;
}

inline std::string write_valid(const fs::path& p, std::vector<data::Frame>* frames = nullptr) {
  std::mt19937 rng(7);
  data::SequenceWriter w(p.string());
  for (const char* name : {"a", "b"}) {
    auto m = small_meta(name);
    w.begin_sequence(m);
    for (int i = 0; i < m.num_frames; ++i) {
      auto f = make_frame(i, m.height, m.width, rng);
      if (frames) frames->push_back(f);
      w.append(f);
    }
    w.end_sequence();
  }
  w.close();
  return p.string();
}

/// `n` identity poses, laid out as the T_base_ee dataset stores them ([n,4,4] row-major).
inline std::vector<double> identity_poses(int n) {
  std::vector<double> p(16 * n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 4; ++d) p[16 * i + 5 * d] = 1.0;
  return p;
}

// Rewrites one dataset of sequence "a" with the given type/shape/content.
inline void replace_dataset(const std::string& file, const std::string& field, hid_t type,
                            std::vector<hsize_t> dims, const void* data) {
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const std::string path = "/sequences/a/" + field;
  if (H5Lexists(f, path.c_str(), H5P_DEFAULT) > 0) H5Ldelete(f, path.c_str(), H5P_DEFAULT);
  if (type >= 0) {
    hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    hid_t ds = H5Dcreate2(f, path.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (data) H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    H5Dclose(ds);
    H5Sclose(space);
  }
  H5Fclose(f);
}
}  // namespace lapfov::testing
