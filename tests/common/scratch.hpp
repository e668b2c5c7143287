#pragma once
// The scratch folder of a test process: every file a test writes goes below it, so that nothing
// is left in the system's temp folder after the process.
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace lapfov::testing {

/// `<temp>/lapfov_test_<pid>`, created on first use and removed with all it holds when the process
/// that created it exits normally (a child forked from it, exiting, leaves it alone; a test that
/// crashes leaves its files for a look). ctest runs each test case as its own process, so test
/// cases running side by side never share one.
inline const std::filesystem::path& process_temp_dir() {
  struct Root {
    pid_t owner = ::getpid();
    std::filesystem::path path =
        std::filesystem::temp_directory_path() / ("lapfov_test_" + std::to_string(owner));
    Root() { std::filesystem::create_directories(path); }
    ~Root() {
      std::error_code ec;
      if (::getpid() == owner) std::filesystem::remove_all(path, ec);
    }
    Root(const Root&) = delete;
    Root& operator=(const Root&) = delete;
  };
  static const Root root;
  return root.path;
}

}  // namespace lapfov::testing
