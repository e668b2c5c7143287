// Every shipped config is accepted by the tool it is for: its keys are that tool's flags (an
// unknown key is refused, exit 2), checked with --help so that nothing runs.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "common/scratch.hpp"

namespace fs = std::filesystem;

namespace {
// The tool a config belongs to, by its name.
std::string tool_for(const std::string& stem) {
  const std::map<std::string, std::string> prefixes = {{"deploy", "deploy"},
                                                       {"servo_sim", "servo_sim"},
                                                       {"seg_", "train_seg"},
                                                       {"robodepth_", "train_robodepth"},
                                                       {"heatmap", "build_heatmap"}};
  for (const auto& [prefix, tool] : prefixes)
    if (stem.rfind(prefix, 0) == 0) return tool;
  return "";
}
}  // namespace

TEST(Configs, EveryShippedConfigIsAcceptedByItsTool) {
  int checked = 0;
  for (const auto& e : fs::directory_iterator(std::string(LAPFOV_SOURCE_DIR) + "/configs")) {
    if (e.path().extension() != ".yaml") continue;
    const std::string stem = e.path().stem().string();
    if (stem == "view_generator") continue;  // planning::ViewGeneratorOptions; no tool's flags
    const std::string tool = tool_for(stem);
    ASSERT_FALSE(tool.empty()) << e.path() << ": which tool reads it?";
    const fs::path log = lapfov::testing::process_temp_dir() / "lapfov_configs.log";
    const std::string cmd = std::string(LAPFOV_BIN_DIR) + "/" + tool + " --config " +
                            e.path().string() + " --help > /dev/null 2> " + log.string();
    const int st = std::system(cmd.c_str());
    std::ifstream in(log);
    const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(WEXITSTATUS(st), 0) << cmd << "\n" << err;
    fs::remove(log);
    ++checked;
  }
  EXPECT_GE(checked, 17);
}
