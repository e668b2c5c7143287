// The sequence reader as a user meets it: inspect_sequence on corrupted files exits non-zero with
// one line naming file, group and field.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "common/run_tool.hpp"
#include "data/sequence_fixtures.hpp"

using namespace lapfov::testing;

namespace {

ToolRun inspect(const std::string& file) {
  return run_command(bin("inspect_sequence --read-frames " + file), tmp_dir() / "inspect.log");
}

void expect_one_line(const std::string& file, const std::vector<std::string>& needles) {
  const ToolRun r = inspect(file);
  EXPECT_NE(r.code, 0) << file;
  for (const auto& n : needles)
    EXPECT_NE(r.output.find(n), std::string::npos) << "missing '" << n << "' in: " << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

}  // namespace

TEST(InspectSequence, AcceptsAValidFile) {
  const auto file = write_valid(tmp_dir() / "ok.h5");
  EXPECT_EQ(inspect(file).code, 0);
}

TEST(InspectSequence, RejectsEachKindOfBadFile) {
  {
    const auto f = write_valid(tmp_dir() / "c_missing.h5");
    replace_dataset(f, "K", -1, {}, nullptr);
    expect_one_line(f, {"c_missing.h5", "/sequences/a/K", "missing dataset"});
  }
  {
    const auto f = write_valid(tmp_dir() / "c_dtype.h5");
    std::vector<int32_t> img(4 * 6 * 8 * 3, 0);
    replace_dataset(f, "images", H5T_NATIVE_INT32, {4, 6, 8, 3}, img.data());
    expect_one_line(f, {"/sequences/a/images", "wrong dtype int32, expected uint8"});
  }
  {
    const auto f = write_valid(tmp_dir() / "c_shape.h5");
    std::vector<uint8_t> tip(4 * 5 * 8, 0);
    replace_dataset(f, "tip_mask", H5T_NATIVE_UINT8, {4, 5, 8}, tip.data());
    expect_one_line(f, {"/sequences/a/tip_mask", "wrong shape [4,5,8], expected [4,6,8]"});
  }
  {
    const auto f = write_valid(tmp_dir() / "c_count.h5");
    const auto p = identity_poses(5);
    replace_dataset(f, "T_base_ee", H5T_NATIVE_DOUBLE, {5, 4, 4}, p.data());
    expect_one_line(f, {"/sequences/a/T_base_ee", "frame-count mismatch: 5 poses for 4 images"});
  }
  {
    const auto f = write_valid(tmp_dir() / "c_nan.h5");
    auto p = identity_poses(4);
    p[16 * 3 + 7] = std::numeric_limits<double>::infinity();
    replace_dataset(f, "T_base_ee", H5T_NATIVE_DOUBLE, {4, 4, 4}, p.data());
    expect_one_line(f, {"/sequences/a/T_base_ee", "frame 3", "non-finite"});
  }
  {
    const auto f = write_valid(tmp_dir() / "c_rigid.h5");
    auto p = identity_poses(4);
    p[16 * 0 + 1] = 0.3;  // shear
    replace_dataset(f, "T_base_ee", H5T_NATIVE_DOUBLE, {4, 4, 4}, p.data());
    expect_one_line(f, {"/sequences/a/T_base_ee", "frame 0", "not a rigid transform"});
  }
  {
    const auto f = write_valid(tmp_dir() / "c_trunc.h5");
    fs::resize_file(f, fs::file_size(f) * 2 / 3);
    expect_one_line(f, {"c_trunc.h5"});
  }
  expect_one_line((tmp_dir() / "does_not_exist.h5").string(), {"does_not_exist.h5", "cannot open"});
}
