// Inputs the fuzz targets (fuzz/, scripts/fuzz.sh) found to break a reader, each now refused as
// bad input (data::DataError, exit 2 in the tools), plus the neighbours of each finding written
// on purpose. The crashing inputs themselves are replayed by ctest's fuzz_replay.* tests.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "common/run_tool.hpp"
#include "lapfov/data/heatmap_io.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/data/sequence.hpp"

namespace data = lapfov::data;

namespace {

// `read` throws a DataError naming `path` and saying `what`.
void expect_data_error(const std::function<void()>& read, const std::string& path,
                       const std::string& what) {
  try {
    read();
    ADD_FAILURE() << path << " accepted; expected a DataError with '" << what << "'";
  } catch (const data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

class FuzzFindings : public lapfov::testing::DirTest {
 protected:
  FuzzFindings() : DirTest("lapfov_test_fuzz_findings") {}

  // A valid heatmap file, then `edit` applied to it through the HDF5 C API (read-write).
  std::string heatmap_with(const std::function<void(hid_t)>& edit) {
    data::HeatmapFile f;
    f.image_width = 16;
    f.image_height = 12;
    f.heatmap = cv::Mat::zeros(12, 16, CV_32FC1);
    f.heatmap.at<float>(5, 7) = 1.0f;
    f.tip_histogram = cv::Mat::zeros(8, 8, CV_64FC1);
    const std::string path = p("heatmap.h5");
    data::write_heatmap_file(path, f);
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    EXPECT_GE(file, 0);
    edit(file);
    H5Fclose(file);
    return path;
  }

  static void expect_refused(const std::string& path, const std::string& what) {
    expect_data_error([&] { data::read_heatmap_file(path); }, path, what);
  }
};

// Replaces the root attribute `name` by one of `n` doubles.
void set_attr(hid_t file, const char* name, const std::vector<double>& v) {
  H5Adelete(file, name);
  const hsize_t n = v.size();
  const hid_t space = v.size() == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr);
  const hid_t attr = H5Acreate2(file, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, H5T_NATIVE_DOUBLE, v.data());
  H5Aclose(attr);
  H5Sclose(space);
}

// Replaces /heatmap by a float dataset of `dims` whose storage `dcpl` describes (never written).
void replace_heatmap(hid_t file, std::vector<hsize_t> dims, hid_t dcpl) {
  H5Ldelete(file, "heatmap", H5P_DEFAULT);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t ds =
      H5Dcreate2(file, "heatmap", H5T_NATIVE_FLOAT, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  EXPECT_GE(ds, 0);
  H5Dclose(ds);
  H5Sclose(space);
}

}  // namespace

// fuzz/regressions/calibration_yaml/key_not_a_scalar.yaml: a map key that is itself a list made
// yaml-cpp's conversion throw out of the reader (not a DataError: exit 1, not 2).
TEST_F(FuzzFindings, CalibrationKeyThatIsNotANameIsRefused) {
  const std::string found =
      std::string(LAPFOV_SOURCE_DIR) + "/fuzz/regressions/calibration_yaml/key_not_a_scalar.yaml";
  EXPECT_THROW(data::read_calibration_yaml(found), data::DataError);
  const std::string path = p("calib.yaml");
  std::ofstream(path) << "K: [[300, 0, 160], [0, 300, 128], [0, 0, 1]]\n[T_ee_cam]: 1\n";
  expect_data_error([&] { data::read_calibration_yaml(path); }, path, ":2: a key must be a name");
}

// The fuzzer's first heatmap crash: a dataset whose data cannot be read (here stored in an
// external file that does not exist) escaped as std::runtime_error.
TEST_F(FuzzFindings, HeatmapWhoseDataCannotBeReadIsBadInput) {
  const std::string path = heatmap_with([](hid_t file) {
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_external(dcpl, "no_such_file.raw", 0, 12 * 16 * sizeof(float));
    replace_heatmap(file, {12, 16}, dcpl);
    H5Pclose(dcpl);
  });
  expect_refused(path, "/heatmap: HDF5 read failed");
}

// A file declares the sizes the reader allocates: a 2^20 x 2^20 heatmap (4 TiB, chunked and
// never written, so the file stays small) is refused before any allocation.
TEST_F(FuzzFindings, HeatmapDeclaringAHugeDatasetIsRefused) {
  const std::string path = heatmap_with([](hid_t file) {
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const hsize_t chunk[2] = {64, 64};
    H5Pset_chunk(dcpl, 2, chunk);
    replace_heatmap(file, {hsize_t{1} << 20, hsize_t{1} << 20}, dcpl);
    H5Pclose(dcpl);
  });
  expect_refused(path, "/heatmap: 1048576x1048576 is larger than a heatmap file holds");
}

// Numeric attributes: a size beyond int (its conversion was undefined), a count that is NaN or
// negative, and an array where one value belongs (H5Aread wrote every element into one double).
TEST_F(FuzzFindings, HeatmapAttributesOutOfRangeOrOfTheWrongShapeAreRefused) {
  expect_refused(heatmap_with([](hid_t f) { set_attr(f, "image_width", {1e300}); }),
                 "attribute image_width missing or invalid");
  expect_refused(heatmap_with([](hid_t f) {
                   set_attr(f, "image_height", {12, 12, 12, 12});
                 }),
                 "attribute image_height missing or invalid");
  expect_refused(heatmap_with([](hid_t f) { set_attr(f, "detections", {std::nan("")}); }),
                 "attribute detections is not a count");
  expect_refused(heatmap_with([](hid_t f) { set_attr(f, "missed", {-1}); }),
                 "attribute missed is not a count");
  // The file the edits start from is accepted.
  EXPECT_EQ(data::read_heatmap_file(heatmap_with([](hid_t) {})).image_width, 16);
}

// fuzz/regressions/heatmap_h5/unfiltered_chunk_stored_short.h5: /tip_histogram's filter pipeline
// emptied, its 8x8 float64 chunk stored in 18 bytes; libhdf5 read 512 bytes from that buffer
// (ASan: heap-buffer-overflow inside H5Dread). Refused before the read.
TEST_F(FuzzFindings, HeatmapWithUnfilteredDataStoredShortIsRefused) {
  const std::string found = std::string(LAPFOV_SOURCE_DIR) +
                            "/fuzz/regressions/heatmap_h5/unfiltered_chunk_stored_short.h5";
  expect_refused(found, "/tip_histogram: 18 bytes stored for the 512 bytes of 8 rows of [8,8]");
}

// fuzz/regressions/sequence_h5/link_name_length_negative.h5: /sequences' link table corrupt, the
// name length came back -1 and sized a std::string (std::length_error out of the reader).
TEST_F(FuzzFindings, SequenceWithAnUnreadableLinkNameIsRefused) {
  const std::string found =
      std::string(LAPFOV_SOURCE_DIR) + "/fuzz/regressions/sequence_h5/link_name_length_negative.h5";
  expect_data_error([&] { data::SequenceFile f(found); }, found,
                    ": /sequences: entry 0: unreadable name");
}

// A sequence declaring 2^23 frames (chunked, never written: the file stays small) is refused
// before its poses are allocated.
TEST_F(FuzzFindings, SequenceDeclaringTooManyFramesIsRefused) {
  const std::string path = p("huge.h5");
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t str = H5Tcopy(H5T_C_S1);
  H5Tset_size(str, std::string(data::kSequenceFormat).size() + 1);
  const hid_t scalar = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(file, "format", str, scalar, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, str, data::kSequenceFormat);
  const hid_t group = H5Gcreate2(file, "/sequences", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t seq = H5Gcreate2(group, "s", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const hsize_t dims[4] = {hsize_t{1} << 23, 8, 8, 3}, chunk[4] = {1, 8, 8, 3};
  const hid_t space = H5Screate_simple(4, dims, nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(dcpl, 4, chunk);
  const hid_t ds =
      H5Dcreate2(seq, "images", H5T_NATIVE_UINT8, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  const hsize_t t_chunk = 1024;
  const hid_t t_space = H5Screate_simple(1, dims, nullptr);
  const hid_t t_dcpl = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(t_dcpl, 1, &t_chunk);
  const hid_t t_ds =
      H5Dcreate2(seq, "timestamps", H5T_NATIVE_DOUBLE, t_space, H5P_DEFAULT, t_dcpl, H5P_DEFAULT);
  for (const hid_t d : {ds, t_ds}) H5Dclose(d);
  for (const hid_t q : {dcpl, t_dcpl}) H5Pclose(q);
  H5Sclose(t_space);
  H5Sclose(space);
  H5Gclose(seq);
  H5Gclose(group);
  H5Aclose(attr);
  H5Sclose(scalar);
  H5Tclose(str);
  H5Fclose(file);
  expect_data_error([&] { data::SequenceFile f(path); }, path,
                    "/sequences/s/images: shape [8388608,8,8,3] is beyond");
}

// fuzz/regressions/heatmap_h5/declared_far_beyond_stored.h5: /tip_points declared 2x9633796
// float64 with 50 compressed bytes stored; libhdf5 allocated 2.7 GB in 13 million blocks reading
// it (libFuzzer's memory limit). Refused before the read.
TEST_F(FuzzFindings, HeatmapDeclaringFarMoreDataThanItStoresIsRefused) {
  const std::string found =
      std::string(LAPFOV_SOURCE_DIR) + "/fuzz/regressions/heatmap_h5/declared_far_beyond_stored.h5";
  expect_refused(found,
                 "/tip_points: 50 bytes stored for the 154140736 bytes of 2 rows of [2,9633796] "
                 "(compressed: beyond deflate's best ratio, 1032:1)");
}

// fuzz/regressions/{heatmap_h5,sequence_h5}/chunk_*wider_than_dataset.h5: chunks declared wider
// than a fixed dimension (an 8x8 /tip_histogram in chunks of 8x233 and 8x2818056, a [3,8,8,3]
// /images in chunks of [1,8,8,65539]); libhdf5 1.10 read past its buffers in H5Dread
// (heap-buffer-overflow, SEGV). Refused before the read.
TEST_F(FuzzFindings, ChunksWiderThanTheDatasetAreRefused) {
  const std::string dir = std::string(LAPFOV_SOURCE_DIR) + "/fuzz/regressions/";
  expect_refused(dir + "heatmap_h5/chunk_wider_than_dataset.h5",
                 "/tip_histogram: chunk dimension 1 is 233 for a dimension of at most 8");
  expect_refused(dir + "heatmap_h5/chunk_far_wider_than_dataset.h5",
                 "/tip_histogram: chunk dimension 1 is 2818056 for a dimension of at most 8");
  const std::string seq = dir + "sequence_h5/chunk_wider_than_dataset.h5";
  expect_data_error([&] { data::SequenceFile f(seq); }, seq,
                    "/sequences/seq000/images: chunk dimension 3 is 65539 for a dimension of at "
                    "most 3");
}

// A layout the writers never use (compact: the data inside the object header, where a corrupt
// header gives libhdf5 a size to copy) is refused before the read, naming it.
TEST_F(FuzzFindings, HeatmapWithACompactDatasetIsRefused) {
  const std::string path = heatmap_with([](hid_t file) {
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_layout(dcpl, H5D_COMPACT);
    replace_heatmap(file, {16, 16}, dcpl);
    H5Pclose(dcpl);
  });
  expect_refused(path, "/heatmap: compact layout (only contiguous and chunked data is read)");
}

// fuzz/regressions/heatmap_h5_objects/partial_with_heatmap.bin (fuzz_heatmap_h5_objects): a file
// marked partial that also holds a /heatmap was read with both, and read_heatmap handed the
// density of part of a run to its consumer as the whole run's.
TEST_F(FuzzFindings, PartialHeatmapFileWithADensityIsRefused) {
  const std::string path = heatmap_with([](hid_t file) { set_attr(file, "partial", {1.0}); });
  expect_refused(path, "present in a partial file");
  expect_data_error([&] { data::read_heatmap(path); }, path, "present in a partial file");
  // The same file not marked partial is a whole result.
  const std::string whole = heatmap_with([](hid_t file) { set_attr(file, "partial", {0.0}); });
  EXPECT_FALSE(data::read_heatmap_file(whole).partial);
}
