// Heatmap HDF5 files (SPEC §3): round trip, and clear errors for a heatmap of the wrong size or
// with NaN at load.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <unistd.h>
#include <filesystem>

#include "common/scratch.hpp"
#include "lapfov/data/heatmap_io.hpp"

using namespace lapfov::data;
namespace fs = std::filesystem;

namespace {

HeatmapFile sample_file() {
  HeatmapFile f;
  f.image_width = 40;
  f.image_height = 30;
  f.heatmap = cv::Mat::zeros(30, 40, CV_32FC1);
  f.heatmap.at<float>(10, 20) = 1.0f;
  f.heatmap.at<float>(11, 20) = 0.5f;
  f.tip_histogram = cv::Mat::zeros(16, 16, CV_64FC1);
  f.tip_histogram.at<double>(5, 8) = 7;
  f.tip_points = (cv::Mat_<double>(2, 4) << 0.5, 0.4, 0, 1, 0.52, 0.41, 1, 2);
  f.representative_rgb = cv::Mat(30, 40, CV_8UC3, cv::Scalar(1, 2, 3));
  f.sources = {"a.mp4", "dir/"};
  f.stats.frames_total = 9;
  f.stats.frames_used = 7;
  f.stats.detections = 6;
  f.stats.bridged = 1;
  f.stats.rejected = 2;
  f.stats.missed = 2;
  f.bandwidth_u = 0.03;
  f.bandwidth_v = 0.04;
  return f;
}

std::string tmp(const std::string& name) {
  return (lapfov::testing::process_temp_dir() / ("lapfov_test_hmio_" + name)).string();
}

// Overwrites one float of /heatmap in place, or replaces the image_width attribute.
void poke_heatmap(const std::string& path, float value) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t ds = H5Dopen2(f, "heatmap", H5P_DEFAULT);
  cv::Mat m(30, 40, CV_32FC1);
  H5Dread(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.data);
  m.at<float>(3, 4) = value;
  H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.data);
  H5Dclose(ds);
  H5Fclose(f);
}
void set_width_attr(const std::string& path, double w) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t a = H5Aopen(f, "image_width", H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_DOUBLE, &w);
  H5Aclose(a);
  H5Fclose(f);
}

// read_heatmap(path) throws a DataError whose message contains `part`.
void expect_load_error(const std::string& path, const std::string& part) {
  try {
    read_heatmap(path);
    ADD_FAILURE() << path << ": loaded, expected an error with \"" << part << "\"";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(HeatmapIo, RoundTrip) {
  const std::string p = tmp("rt.h5");
  const HeatmapFile f = sample_file();
  write_heatmap_file(p, f);
  const HeatmapFile g = read_heatmap_file(p);
  EXPECT_EQ(cv::norm(f.heatmap, g.heatmap, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.tip_histogram, g.tip_histogram, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.tip_points, g.tip_points, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.representative_rgb, g.representative_rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(g.sources, f.sources);
  EXPECT_EQ(g.stats.frames_used, 7);
  EXPECT_EQ(g.stats.rejected, 2);
  EXPECT_EQ(g.image_width, 40);
  EXPECT_DOUBLE_EQ(g.bandwidth_v, 0.04);
  EXPECT_FALSE(g.partial);
  EXPECT_EQ(read_heatmap(p).size(), cv::Size(40, 30));
  fs::remove(p);
}

TEST(HeatmapIo, PartialHasNoHeatmap) {
  const std::string p = tmp("partial.h5");
  HeatmapFile f = sample_file();
  f.partial = true;
  f.heatmap = cv::Mat();
  write_heatmap_file(p, f);
  EXPECT_TRUE(read_heatmap_file(p).partial);
  expect_load_error(p, "partial");
  fs::remove(p);
}

TEST(HeatmapIo, NanAtLoadIsAClearError) {
  const std::string p = tmp("nan.h5");
  write_heatmap_file(p, sample_file());
  poke_heatmap(p, NAN);
  expect_load_error(p, "/heatmap: contains NaN");
  fs::remove(p);
}

TEST(HeatmapIo, WrongSizeAtLoadIsAClearError) {
  const std::string p = tmp("size.h5");
  write_heatmap_file(p, sample_file());
  set_width_attr(p, 64);
  expect_load_error(p, "does not match the image size");
  fs::remove(p);
}

TEST(HeatmapIo, OtherBadFiles) {
  EXPECT_THROW(read_heatmap_file(tmp("absent.h5")), DataError);
  const std::string p = tmp("junk.h5");
  {
    std::FILE* f = std::fopen(p.c_str(), "w");
    std::fputs("not hdf5", f);
    std::fclose(f);
  }
  EXPECT_THROW(read_heatmap_file(p), DataError);
  HeatmapFile f = sample_file();
  f.heatmap.at<float>(0, 0) = NAN;
  EXPECT_THROW(write_heatmap_file(p, f), DataError);
  fs::remove(p);
}
