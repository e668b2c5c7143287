// The test processes' scratch folder (common/scratch.hpp): what a test writes is gone once its
// process has exited, so that a thousand ctest runs leave the temp folder as they found it.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <gtest/gtest.h>

#include "common/run_tool.hpp"

namespace fs = std::filesystem;

namespace {

// The folder is `<temp>/lapfov_test_<pid>`, made on first use; the test writes a file in a
// subfolder of it and prints the folder (run on its own by the test below, as well as by ctest).
TEST(Scratch, HoldsWhatATestWrites) {
  const fs::path dir = lapfov::testing::process_temp_dir();
  EXPECT_EQ(dir, fs::temp_directory_path() / ("lapfov_test_" + std::to_string(::getpid())));
  EXPECT_TRUE(fs::is_directory(dir));
  fs::create_directories(dir / "sub");
  std::ofstream(dir / "sub" / "f.txt") << "x";
  EXPECT_TRUE(fs::exists(dir / "sub" / "f.txt"));
  std::cout << "scratch: " << dir.string() << "\n";
}

// This binary run as ctest runs it, one test in a process, with TMPDIR set to an empty folder:
// the folder is empty again once the process has exited.
TEST(Scratch, IsRemovedWithEverythingInItWhenTheProcessExits) {
  const fs::path tmp = lapfov::testing::per_test_dir("lapfov_scratch_");
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  const lapfov::testing::ToolRun r = lapfov::testing::run_command(
      "TMPDIR='" + tmp.string() + "' '" + exe + "' --gtest_filter=Scratch.HoldsWhatATestWrites",
      tmp.string() + ".log", lapfov::testing::Capture::kStdoutAndStderr);
  ASSERT_EQ(r.code, 0) << r.output;
  // It wrote where TMPDIR said, in a folder of its own...
  EXPECT_NE(r.output.find("scratch: " + (tmp / "lapfov_test_").string()), std::string::npos)
      << r.output;
  // ... and left nothing there.
  std::string left;
  for (const auto& e : fs::recursive_directory_iterator(tmp)) left += e.path().string() + "\n";
  EXPECT_EQ(left, "");
}

// A child forked from a test process (a writer killed on purpose, a node under test) that exits
// normally leaves its parent's folder alone: the folder belongs to the process that made it.
TEST(Scratch, AForkedChildThatExitsLeavesItsParentsFolder) {
  const fs::path dir = lapfov::testing::process_temp_dir();
  std::ofstream(dir / "keep.txt") << "x";
  std::fflush(nullptr);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::ofstream(lapfov::testing::process_temp_dir() / "child.txt") << "y";
    std::exit(0);  // a normal exit: static destructors run in the child too
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_TRUE(fs::exists(dir / "keep.txt"));
  EXPECT_TRUE(fs::exists(dir / "child.txt"));
}

}  // namespace
