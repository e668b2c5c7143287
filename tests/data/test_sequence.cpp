#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "lapfov/core/se3.hpp"
#include "lapfov/data/pair_sampler.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/data/sequence.hpp"

using namespace lapfov;
namespace fs = std::filesystem;

#include "data/sequence_fixtures.hpp"

using namespace lapfov::testing;

namespace {

std::string error_of(const std::string& file) {
  try {
    data::SequenceFile f(file);
  } catch (const data::DataError& e) {
    return e.what();
  }
  return "";
}

// The DataError `read(path)` throws once `text` is written to `path`, or "no error".
template <class Read>
std::string error_after_writing(const std::string& path, const std::string& text, Read read) {
  std::ofstream(path) << text;
  try {
    read(path);
  } catch (const data::DataError& e) {
    return e.what();
  }
  return "no error";
}

// SequenceFile refuses a fresh valid file `name` whose /sequences/a/<field> replace_dataset has
// replaced (type -1: removed), with a message containing each of `parts`.
void expect_refused_with(const std::string& name, const std::string& field, hid_t type,
                         std::vector<hsize_t> dims, const void* data,
                         std::initializer_list<const char*> parts) {
  const auto file = write_valid(tmp_dir() / name);
  replace_dataset(file, field, type, std::move(dims), data);
  const auto err = error_of(file);
  for (const char* part : parts) EXPECT_NE(err.find(part), std::string::npos) << err;
}

}  // namespace

TEST(Sequence, RoundTripIsExact) {
  const fs::path p = tmp_dir() / "rt.h5";
  std::vector<data::Frame> frames;
  write_valid(p, &frames);
  data::SequenceFile f(p.string());
  ASSERT_EQ(f.names().size(), 2u);
  int k = 0;
  for (const auto& name : f.names()) {
    const auto& m = f.meta(name);
    const auto ref = small_meta(name);
    EXPECT_EQ(m.num_frames, 4);
    EXPECT_EQ(m.height, 6);
    EXPECT_EQ(m.width, 8);
    EXPECT_EQ(m.K, ref.K);
    EXPECT_EQ(m.T_ee_cam, ref.T_ee_cam);
    EXPECT_EQ(m.dist, ref.dist);
    EXPECT_TRUE(m.has_depth && m.has_tip_mask && m.has_tool_mask);
    for (int i = 0; i < m.num_frames; ++i, ++k) {
      const auto fr = f.read_frame(name, i);
      const auto& g = frames[k];
      EXPECT_EQ(cv::norm(fr.image, g.image, cv::NORM_INF), 0.0);
      EXPECT_EQ(cv::norm(fr.depth, g.depth, cv::NORM_INF), 0.0);
      EXPECT_EQ(cv::norm(fr.tip_mask, g.tip_mask, cv::NORM_INF), 0.0);
      EXPECT_EQ(cv::norm(fr.tool_mask, g.tool_mask, cv::NORM_INF), 0.0);
      EXPECT_EQ(fr.T_base_ee, g.T_base_ee);  // bit-exact doubles
      EXPECT_EQ(fr.timestamp_s, g.timestamp_s);
    }
  }
  EXPECT_THROW(f.read_frame("a", 4), std::out_of_range);
}

TEST(Sequence, CameraMetaCarriesSizeIntrinsicsAndDistortionOnlyWhenThereIsSome) {
  core::PinholeCamera cam = core::PinholeCamera::from_hfov(64, 48, 1.0);
  const Eigen::Matrix4d T = core::make_transform(core::exp_so3({0.1, 0, 0}), {0, 0, 0.02});
  const data::SequenceMeta plain = data::camera_sequence_meta("p", 5, cam, T);
  EXPECT_EQ(plain.name, "p");
  EXPECT_EQ(plain.num_frames, 5);
  EXPECT_EQ(plain.width, 64);
  EXPECT_EQ(plain.height, 48);
  EXPECT_EQ(plain.K, cam.K());
  EXPECT_EQ(plain.T_ee_cam, T);
  EXPECT_TRUE(plain.dist.empty());
  EXPECT_FALSE(plain.has_depth || plain.has_tip_mask || plain.has_tool_mask);
  cam.dist = {0.1, -0.02, 0.001, 0.0, 0.003};
  EXPECT_EQ(data::camera_sequence_meta("d", 5, cam, T).dist,
            (std::vector<double>{0.1, -0.02, 0.001, 0.0, 0.003}));
}

TEST(Sequence, ReadsOnlyTheRequestedLabelFields) {
  const fs::path p = tmp_dir() / "fields.h5";
  std::vector<data::Frame> frames;
  write_valid(p, &frames);
  data::SequenceFile f(p.string());
  const std::string name = f.names().front();
  const auto& g = frames[2];
  const auto tool = f.read_frame(name, 2, data::FrameFields::tool_mask_only());
  EXPECT_EQ(cv::norm(tool.image, g.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(tool.tool_mask, g.tool_mask, cv::NORM_INF), 0.0);
  EXPECT_TRUE(tool.depth.empty());
  EXPECT_TRUE(tool.tip_mask.empty());
  EXPECT_EQ(tool.T_base_ee, g.T_base_ee);
  const auto labels = f.read_frame(name, 2, data::FrameFields::depth_and_tip());
  EXPECT_EQ(cv::norm(labels.depth, g.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(labels.tip_mask, g.tip_mask, cv::NORM_INF), 0.0);
  EXPECT_TRUE(labels.tool_mask.empty());
  const auto bare = f.read_frame(name, 2, data::FrameFields::image_only());
  EXPECT_EQ(cv::norm(bare.image, g.image, cv::NORM_INF), 0.0);
  EXPECT_TRUE(bare.depth.empty() && bare.tip_mask.empty() && bare.tool_mask.empty());
  EXPECT_EQ(bare.timestamp_s, g.timestamp_s);
}

TEST(Sequence, RejectsMissingDataset) {
  expect_refused_with("missing.h5", "T_ee_cam", -1, {}, nullptr,
                      {"missing.h5", "/sequences/a/T_ee_cam", "missing dataset"});
}

TEST(Sequence, RejectsWrongDtype) {
  const std::vector<float> poses(4 * 16, 0.f);
  expect_refused_with("dtype.h5", "T_base_ee", H5T_NATIVE_FLOAT, {4, 4, 4}, poses.data(),
                      {"/sequences/a/T_base_ee", "wrong dtype float32, expected float64"});
}

TEST(Sequence, RejectsWrongShape) {
  const std::vector<float> depth(4 * 6 * 7, 0.f);
  expect_refused_with("shape.h5", "depth", H5T_NATIVE_FLOAT, {4, 6, 7}, depth.data(),
                      {"/sequences/a/depth", "wrong shape [4,6,7], expected [4,6,8]"});
}

TEST(Sequence, RejectsFrameCountMismatch) {
  expect_refused_with("count.h5", "T_base_ee", H5T_NATIVE_DOUBLE, {3, 4, 4},
                      identity_poses(3).data(),
                      {"/sequences/a/T_base_ee", "frame-count mismatch: 3 poses for 4 images"});
}

TEST(Sequence, RejectsNonFiniteAndNonRigidPose) {
  std::vector<double> nan = identity_poses(4), scaled = identity_poses(4);
  nan[16 * 2 + 3] = std::nan("");
  scaled[16 * 1 + 0] = 1.5;  // not a rotation
  expect_refused_with("nan.h5", "T_base_ee", H5T_NATIVE_DOUBLE, {4, 4, 4}, nan.data(),
                      {"/sequences/a/T_base_ee: frame 2", "non-finite"});
  expect_refused_with("scaled.h5", "T_base_ee", H5T_NATIVE_DOUBLE, {4, 4, 4}, scaled.data(),
                      {"/sequences/a/T_base_ee: frame 1", "orthonormal"});
}

TEST(Sequence, RejectsTruncatedFile) {
  const auto file = write_valid(tmp_dir() / "trunc.h5");
  const auto size = fs::file_size(file);
  fs::resize_file(file, size / 2);
  std::string err;
  try {
    data::SequenceFile f(file);
    for (const auto& n : f.names())
      for (int i = 0; i < f.meta(n).num_frames; ++i) f.read_frame(n, i);
  } catch (const data::DataError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find("trunc.h5"), std::string::npos) << err;
}

// Frames a file declares but does not store (a chunked /images of 4 frames with one chunk written;
// libhdf5 1.10 has read past its buffers on such files, fuzz/) are refused before any H5Dread.
TEST(Sequence, RejectsFramesDeclaredButNotStored) {
  const auto file = write_valid(tmp_dir() / "sparse.h5");
  replace_dataset(file, "images", -1, {}, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hsize_t dims[4] = {4, 6, 8, 3}, chunk[4] = {1, 6, 8, 3}, start[4] = {0, 0, 0, 0};
  const hid_t space = H5Screate_simple(4, dims, nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(dcpl, 4, chunk);
  const hid_t ds =
      H5Dcreate2(f, "/sequences/a/images", H5T_NATIVE_UINT8, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  const std::vector<std::uint8_t> frame(6 * 8 * 3, 128);
  const hid_t row = H5Screate_simple(4, chunk, nullptr);
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, chunk, nullptr);
  ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_UINT8, row, space, H5P_DEFAULT, frame.data()), 0);
  H5Sclose(row);
  H5Dclose(ds);
  H5Pclose(dcpl);
  H5Sclose(space);
  H5Fclose(f);
  const auto err = error_of(file);
  EXPECT_NE(err.find("/sequences/a/images: 144 bytes stored for the 576 bytes of 4 rows of "
                     "[4,6,8,3]"),
            std::string::npos)
      << err;
}

TEST(Sequence, RejectsMissingFileAndWrongFormat) {
  EXPECT_NE(error_of((tmp_dir() / "nope.h5").string()).find("cannot open"), std::string::npos);
  const auto file = (tmp_dir() / "text.h5").string();
  std::ofstream(file) << "not hdf5";
  EXPECT_NE(error_of(file).find("not an HDF5 file"), std::string::npos);
}

TEST(Sequence, WriterRejectsBadFramesAndShortSequences) {
  data::SequenceWriter w((tmp_dir() / "w.h5").string());
  auto m = small_meta("s", 2);
  w.begin_sequence(m);
  std::mt19937 rng(1);
  auto f = make_frame(0, m.height, m.width, rng);
  f.T_base_ee(0, 3) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(w.append(f), data::DataError);
  auto g = make_frame(0, m.height + 1, m.width, rng);
  EXPECT_THROW(w.append(g), data::DataError);
  w.append(make_frame(0, m.height, m.width, rng));
  EXPECT_THROW(w.end_sequence(), data::DataError);  // 1 of 2 frames
}

TEST(PairSampler, CountsMatchTheFormula) {
  EXPECT_TRUE(data::hierarchical_pairs(0).empty());
  EXPECT_TRUE(data::hierarchical_pairs(1).empty());
  // N = 2: only (0,1). N = 3: (0,1), (1,2), (0,2).
  EXPECT_EQ(data::hierarchical_pairs(2).size(), 1u);
  EXPECT_EQ(data::hierarchical_pairs(3).size(), 3u);
  // N = 9: 8 + 7 + 3 + 1.
  const auto p9 = data::hierarchical_pairs(9);
  EXPECT_EQ(p9.size(), 19u);
  // Brute force over the set definition for several N, including the protocol's 120.
  for (int N : {2, 3, 9, 17, 120}) {
    std::set<std::pair<int, int>> expected;
    int L = 0;
    while ((1 << (L + 1)) <= N - 1) ++L;
    for (int l = 0; l <= L; ++l)
      for (int m = 0; m < N; ++m)
        for (int n = m + 1; n < N; ++n)
          if (n - m == (1 << l) && m % (1 << std::max(l - 1, 0)) == 0) expected.insert({m, n});
    const auto got = data::hierarchical_pairs(N);
    std::set<std::pair<int, int>> got_set;
    for (const auto& p : got) {
      EXPECT_EQ(p.n - p.m, 1 << p.level);
      got_set.insert({p.m, p.n});
    }
    EXPECT_EQ(got_set.size(), got.size()) << "duplicates for N=" << N;
    EXPECT_EQ(got_set, expected) << "N=" << N;
  }
  // N = 120: levels 0..6 (2^6 = 64 <= 119).
  EXPECT_EQ(data::hierarchical_pairs(120).back().level, 6);
}

TEST(PairSampler, LevelBalancedSubsetGivesEveryLevelAnEqualShareUntilItRunsOut) {
  // Two sequences of N = 30: 78 pairs each, levels 0..4 with 29/28/13/6/2 pairs.
  std::vector<int> levels;
  for (int s = 0; s < 2; ++s)
    for (const auto& p : data::hierarchical_pairs(30)) levels.push_back(p.level);
  ASSERT_EQ(levels.size(), 156u);
  std::mt19937 rng(3);
  auto count_levels = [&](const std::vector<int>& idx) {
    std::map<int, int> c;
    for (int i : idx) ++c[levels[i]];
    return c;
  };
  // 20 pairs: 4 from each of the 5 levels.
  auto a = data::level_balanced_subset(levels, 20, rng);
  EXPECT_EQ(std::set<int>(a.begin(), a.end()).size(), 20u);
  for (const auto& [l, n] : count_levels(a)) EXPECT_EQ(n, 4) << "level " << l;
  // 52 pairs: level 4 runs out at 4 and level 3 at 12; levels 0-2 then fill up to 12 each.
  auto b = data::level_balanced_subset(levels, 52, rng);
  EXPECT_EQ(std::set<int>(b.begin(), b.end()).size(), 52u);
  const auto cb = count_levels(b);
  EXPECT_EQ(cb.at(4), 4);
  for (int l = 0; l < 4; ++l) EXPECT_EQ(cb.at(l), 12) << "level " << l;
  // Uniform subsets would give level 4 about 2.6 % of the pairs; here it is one fifth.
  // All of them: a permutation of every index. Out of range: refused.
  auto c = data::level_balanced_subset(levels, 156, rng);
  EXPECT_EQ(std::set<int>(c.begin(), c.end()).size(), 156u);
  EXPECT_THROW(data::level_balanced_subset(levels, 157, rng), std::invalid_argument);
  EXPECT_THROW(data::level_balanced_subset(levels, -1, rng), std::invalid_argument);
  EXPECT_TRUE(data::level_balanced_subset({}, 0, rng).empty());
  // The order is shuffled, not grouped by level.
  std::vector<int> first_levels;
  for (int i = 0; i < 20; ++i) first_levels.push_back(levels[a[i]]);
  EXPECT_FALSE(std::is_sorted(first_levels.begin(), first_levels.end()));
}

TEST(PoseImport, ReadsBothRowFormatsAndRejectsBadRows) {
  const auto dir = tmp_dir();
  const auto p = (dir / "poses.csv").string();
  std::ofstream(p)
      << "t,x,y,z,qx,qy,qz,qw\n0.0,0.1,0.2,0.3,0,0,0,1\n0.1,0.1,0.2,0.31,0,0,0.7071068,0.7071068\n";
  const auto poses = data::read_pose_csv(p);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_NEAR(poses[1].T_base_ee(2, 3), 0.31, 1e-12);
  EXPECT_NEAR(poses[1].T_base_ee(1, 0), 1.0, 1e-6);  // 90 deg about z
  const auto q = (dir / "poses16.csv").string();
  std::ofstream(q) << "1,0,0,0.5,0,1,0,0,0,0,1,0,0,0,0,1\n";
  EXPECT_NEAR(data::read_pose_csv(q)[0].T_base_ee(0, 3), 0.5, 1e-12);
  const auto bad = (dir / "bad.csv").string();
  std::ofstream(bad) << "0,0,0,0,0,0,0,2\n";
  EXPECT_THROW(data::read_pose_csv(bad), data::DataError);
  std::ofstream(bad) << "0,0,0,nan,0,0,0,1\n";
  EXPECT_THROW(data::read_pose_csv(bad), data::DataError);
}

// The columns are found by header name: the same poses in another column order read the same;
// the matrix form too, by T_base_ee_RC names; header-less only in the default order.
TEST(PoseImport, HeaderNamesTheColumnsInAnyOrder) {
  const auto dir = tmp_dir();
  const auto ref = (dir / "ref.csv").string(), shuffled = (dir / "shuffled.csv").string();
  std::ofstream(ref) << "0.5,0.1,0.2,0.3,0,0,0.7071068,0.7071068\n"
                        "0.6,-0.1,0.25,0.31,0.5,0.5,0.5,0.5\n";
  std::ofstream(shuffled) << "t,qw,qx,qy,qz,x,y,z\n"
                             "0.5,0.7071068,0,0,0.7071068,0.1,0.2,0.3\n"
                             "0.6,0.5,0.5,0.5,0.5,-0.1,0.25,0.31\n";
  const auto a = data::read_pose_csv(ref), b = data::read_pose_csv(shuffled);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(a[i].t_s, b[i].t_s);
    EXPECT_TRUE(a[i].T_base_ee.isApprox(b[i].T_base_ee, 1e-12)) << i;
  }
  EXPECT_NEAR(b[0].T_base_ee(1, 0), 1.0, 1e-6);  // 90 deg about z, not a misread quaternion
  EXPECT_NEAR(b[1].T_base_ee(1, 3), 0.25, 1e-12);
  // Matrix by name, columns reversed, no t: t from the row index.
  std::string header, row;
  for (int i = 15; i >= 0; --i) {
    header += std::string(i == 15 ? "" : ",") + "T_base_ee_" + std::to_string(i / 4) +
              std::to_string(i % 4);
    const double m[16] = {0, -1, 0, 0.4, 1, 0, 0, 0.1, 0, 0, 1, 0.3, 0, 0, 0, 1};
    row += std::string(i == 15 ? "" : ",") + std::to_string(m[i]);
  }
  const auto mat = (dir / "matrix.csv").string();
  std::ofstream(mat) << header << "\n" << row << "\n" << row << "\n";
  const auto c = data::read_pose_csv(mat, 0.25);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].T_base_ee(0, 3), 0.4);
  EXPECT_DOUBLE_EQ(c[0].T_base_ee(0, 1), -1.0);
  EXPECT_DOUBLE_EQ(c[1].t_s, 0.25);
}

TEST(PoseImport, HeaderWithUnknownOrMissingColumnsIsRefusedNamingThem) {
  const auto p = (tmp_dir() / "hdr.csv").string();
  auto error_of = [&](const std::string& text) {
    return error_after_writing(p, text, [](const std::string& f) { data::read_pose_csv(f); });
  };
  const std::string row = "\n0,0,0,0,0,0,0,1\n";
  std::string e = error_of("t,x,y,z,qx,qy,qz,w" + row);
  EXPECT_NE(e.find(p + ":1: pose header: unknown column 'w' (did you mean 'qw'?); missing 'qw'"),
            std::string::npos)
      << e;
  e = error_of("time,x,y,z,qx,qy,qz,qw" + row);
  EXPECT_NE(e.find("unknown column 'time' (did you mean 't'?); missing 't'"), std::string::npos)
      << e;
  e = error_of("t,x,y,z,qx,qy,qz,qw,extra\n0,0,0,0,0,0,0,1,5\n");
  EXPECT_NE(e.find("unknown column 'extra'"), std::string::npos) << e;
  e = error_of("t,x,x,z,qx,qy,qz,qw" + row);
  EXPECT_NE(e.find("duplicated 'x'; missing 'y'"), std::string::npos) << e;
  e = error_of("t,x,y,z,qx,qy,qz" + row);
  EXPECT_NE(e.find("missing 'qw'"), std::string::npos) << e;
  // A row that does not match its header is refused by line.
  e = error_of("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n0,0,0,0,0,0,1\n");
  EXPECT_NE(e.find(p + ":3: expected 8 values, got 7"), std::string::npos) << e;
  // Header-less: only the documented orders (8, 16 or 17 values).
  e = error_of("0,0,0,0,0,1,0,0,0\n");
  EXPECT_NE(e.find(p + ":1: expected 8 (t,x,y,z,qx,qy,qz,qw), 16 or 17 values, got 9"),
            std::string::npos)
      << e;
}

TEST(PoseImport, PointCsvReadsByHeaderAndRefusesBadRowsByLine) {
  const auto p = (tmp_dir() / "points.csv").string();
  std::ofstream(p) << "# tips\ny,frame,x\n\n2.5,0,1\n7,3,-4\n";
  const auto pts = data::read_point_csv(p);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(pts[0].frame, 0);
  EXPECT_DOUBLE_EQ(pts[0].x, 1.0);
  EXPECT_DOUBLE_EQ(pts[0].y, 2.5);
  EXPECT_EQ(pts[1].frame, 3);
  EXPECT_DOUBLE_EQ(pts[1].x, -4.0);
  auto error_of = [&](const std::string& text) {
    return error_after_writing(p, text, [](const std::string& f) { data::read_point_csv(f); });
  };
  EXPECT_NE(error_of("frame,x,x\n")
                .find(p + ":1: header must be the columns frame,x,y (any "
                          "order), got 'x' twice"),
            std::string::npos);
  EXPECT_NE(error_of("frame,x\n0,1\n").find(p + ":1: header must name the columns frame, x and y"),
            std::string::npos);
  EXPECT_NE(error_of("frame,x,y\n0,1\n").find(p + ":2: expected 3 numbers"), std::string::npos);
  EXPECT_NE(error_of("frame,x,y\n0,1,nan\n").find(p + ":2: non-finite value"), std::string::npos);
  EXPECT_NE(error_of("frame,x,y\n1.5,1,2\n").find(p + ":2: frame must be an integer >= 0"),
            std::string::npos);
  EXPECT_NE(error_of("frame,x,y\n").find(p + ": no points in file"), std::string::npos);
  EXPECT_NE(error_of("frame,x,y\n0,a,2\n").find(p + ":2: expected 3 numbers"), std::string::npos);
}

TEST(PoseImport, CalibrationUnknownKeyNamesFileLineAndClosestKey) {
  const auto p = (tmp_dir() / "calib_typo.yaml").string();
  std::ofstream(p) << "K: [[300, 0, 160], [0, 300, 128], [0, 0, 1]]\n"
                      "distortion: [0.1, 0, 0, 0, 0]\n"
                      "T_ee_cam: [1,0,0,0, 0,1,0,0, 0,0,1,0.2, 0,0,0,1]\n";
  try {
    data::read_calibration_yaml(p);
    FAIL() << "a misspelt dist must not import without distortion";
  } catch (const data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find(p + ":2: unknown key 'distortion'; did you mean 'dist'?"),
              std::string::npos)
        << e.what();
  }
}

TEST(PoseImport, CalibrationImageSizeAndResiduals) {
  const auto p = (tmp_dir() / "calib_size.yaml").string();
  const std::string base =
      "K: [[300, 0, 160], [0, 300, 128], [0, 0, 1]]\n"
      "T_ee_cam: [1,0,0,0, 0,1,0,0, 0,0,1,0.2, 0,0,0,1]\n";
  std::ofstream(p) << base << "image_size: [320, 256]\nresiduals: {reprojection_rms_px: 0.2}\n";
  const auto c = data::read_calibration_yaml(p);
  EXPECT_EQ(c.image_width, 320);
  EXPECT_EQ(c.image_height, 256);
  std::ofstream(p) << base;
  EXPECT_EQ(data::read_calibration_yaml(p).image_width, 0);  // not given
  for (const char* bad : {"image_size: [320]\n", "image_size: [320, 0]\n",
                          "image_size: [320.5, 256]\n", "image_size: big\n"}) {
    std::ofstream(p) << base << bad;
    try {
      data::read_calibration_yaml(p);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const data::DataError& e) {
      EXPECT_NE(std::string(e.what()).find(p + ": image_size"), std::string::npos) << e.what();
    }
  }
}

TEST(PoseImport, CalibrationYamlNamesMissingField) {
  const auto p = (tmp_dir() / "calib.yaml").string();
  std::ofstream(p) << "K: [[300, 0, 160], [0, 300, 128], [0, 0, 1]]\ndist: [0.1, 0, 0, 0, 0]\n";
  try {
    data::read_calibration_yaml(p);
    FAIL() << "expected DataError";
  } catch (const data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("T_ee_cam: missing"), std::string::npos) << e.what();
  }
  std::ofstream(p, std::ios::app) << "T_ee_cam: [1,0,0,0, 0,1,0,0, 0,0,1,0.2, 0,0,0,1]\n";
  const auto c = data::read_calibration_yaml(p);
  EXPECT_DOUBLE_EQ(c.K(0, 2), 160.0);
  EXPECT_DOUBLE_EQ(c.T_ee_cam(2, 3), 0.2);
}
