// scripts/check_docs.sh, the docs-against-the-tree check CI runs, on made-up trees.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/run_tool.hpp"

namespace fs = std::filesystem;
using lapfov::testing::Capture;

// scripts/check_docs.sh on a small made-up tree: every kind of broken reference is reported, a
// clean tree passes.
TEST(CheckDocs, ReportsEveryKindOfBrokenReference) {
  const fs::path dir = lapfov::testing::per_test_dir("lapfov_check_docs_");
  fs::create_directories(dir / "scripts");
  fs::create_directories(dir / "docs");
  fs::create_directories(dir / "configs");
  fs::copy_file(std::string(LAPFOV_SOURCE_DIR) + "/scripts/check_docs.sh",
                dir / "scripts" / "check_docs.sh");
  std::ofstream(dir / "CMakeLists.txt") << "lapfov_executable(tool SOURCES tool.cpp)\n";
  std::ofstream(dir / "tool.cpp")
      << "app.add_option(\"--out,-o\", x); add_option(\"--seed\", y);\n";
  std::ofstream(dir / "configs" / "a.yaml") << "seed: 1\n";
  std::ofstream(dir / "docs" / "f.md") << "# F\n## Exit codes\n[back](../README.md)\n";
  auto check = [&](const std::string& readme) {
    std::ofstream(dir / "README.md") << readme;
    return lapfov::testing::run_command((dir / "scripts" / "check_docs.sh").string(),
                                        dir / "log.txt", Capture::kStdoutAndStderr);
  };
  const auto ok = check(
      "# T\n[f](docs/f.md#exit-codes) [t](#t)\n```sh\nbuild/bin/tool --out data/x.h5 --seed 1\n"
      "build/bin/tool --config configs/a.yaml --out data/x.h5/y\n# yours: mine/\n"
      "build/bin/tool --out mine/z\n```\n");
  EXPECT_EQ(ok.code, 0) << ok.output;
  // A binary file (an HDF5 attribute, say) that recorded where it was made (the path is put
  // together so that this source file holds none).
  const std::string made_in = std::string("/") + "tmp/tmp.x1";
  std::ofstream(dir / "seed.h5", std::ios::binary)
      << std::string("\x89HDF\0sources\0", 14) << made_in << "/synth.h5\n";
  const auto bad = check(
      "# T\n[s](../shared/SPEC.md) [a](docs/f.md#nope) [g](docs/gone.md)\n```sh\n"
      "build/bin/tool --seeed 1 --config configs/b.yaml\nbuild/bin/nosuch --out y\n"
      "scripts/run_main.sh\nbuild/bin/tool --out z data/never.h5\n```\n");
  EXPECT_EQ(bad.code, 1) << bad.output;
  for (const char* needle :
       {"link ../shared/SPEC.md: points outside the repository",
        "link docs/f.md#nope: no heading #nope in docs/f.md", "link docs/gone.md: no such file",
        "tool --seeed: no such option in the sources", "configs/b.yaml: no such file",
        "no executable target 'nosuch' in CMake", "scripts/run_main.sh: no such file",
        "data/never.h5: no such file, and no earlier command writes it",
        "seed.h5: holds an absolute machine path"})
    EXPECT_NE(bad.output.find(needle), std::string::npos) << needle << "\n" << bad.output;
  EXPECT_NE(bad.output.find("(" + made_in + ")"), std::string::npos) << bad.output;
  fs::remove_all(dir);
}
