// scripts/ctest_under_load.sh's resume rule on a made-up repository: a series goes on only from a
// record whose every run passed, of one commit, in a checkout that holds that commit's code (it
// may differ in Markdown pages no test reads).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/run_tool.hpp"

namespace fs = std::filesystem;
using lapfov::testing::Capture;

namespace {

class CtestUnderLoad : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = lapfov::testing::per_test_dir("lapfov_ctest_under_load_");
    repo_ = dir_ / "repo";
    fs::create_directories(repo_ / "scripts");
    fs::create_directories(repo_ / "docs" / "results");
    fs::create_directories(repo_ / "build" / "bin");
    fs::create_directories(dir_ / "shared" / "data" / "real" / "cholecseg8k_video01");
    for (const char* f : {"ctest_under_load.sh", "lib.sh"})
      fs::copy_file(fs::path(LAPFOV_SOURCE_DIR) / "scripts" / f, repo_ / "scripts" / f);
    std::ofstream(repo_ / "code.cpp") << "int main() {}\n";
    std::ofstream(repo_ / "docs" / "RESULTS.md") << "# Results\n";
    std::ofstream(repo_ / ".gitignore") << "/build/\n/runs/\n";
    ASSERT_EQ(git("init -q") + git("add -A") + git("commit -qm first"), 0);
    commit_ = head();
  }
  void TearDown() override { fs::remove_all(dir_); }

  int git(const std::string& args) {
    return lapfov::testing::run_command(
               "git -C '" + repo_.string() + "' -c user.name=t -c user.email=t@example.org " + args,
               dir_ / "git.log", Capture::kStdoutAndStderr)
        .code;
  }
  std::string head() {
    lapfov::testing::run_command("git -C '" + repo_.string() + "' rev-parse HEAD",
                                 dir_ / "head.txt", Capture::kStdoutAndStderr);
    std::ifstream in(dir_ / "head.txt");
    std::string h;
    in >> h;
    return h;
  }
  // A record of `runs` runs of `commit`, the last one's exit status `last_exit`.
  void write_record(int runs, const std::string& commit, int last_exit = 0) {
    std::ofstream out(record_());
    out << "run\texit\tpassed\ttotal\tseconds\tload_average\tcommit\tcheckout\tfinished_utc\n";
    for (int i = 1; i <= runs; ++i)
      out << i << '\t' << (i == runs ? last_exit : 0) << "\t440\t440\t500\t6.1\t" << commit << '\t'
          << commit << "\t2026-12-18T12:00:00Z\n";
  }
  lapfov::testing::ToolRun resume(int runs) {
    return lapfov::testing::run_command("RECORD='" + record_().string() + "' RESUME=1 bash '" +
                                            (repo_ / "scripts" / "ctest_under_load.sh").string() +
                                            "' '" + (repo_ / "build").string() + "' " +
                                            std::to_string(runs),
                                        dir_ / "run.log", Capture::kStdoutAndStderr);
  }
  fs::path record_() const { return repo_ / "docs" / "results" / "load.tsv"; }

  fs::path dir_, repo_;
  std::string commit_;
};

TEST_F(CtestUnderLoad, ResumesACompleteRecordOfTheSameCodeAfterCommitsOfPagesOnly) {
  write_record(3, commit_);
  std::ofstream(repo_ / "docs" / "RESULTS.md", std::ios::app) << "3 runs passed.\n";
  std::ofstream(repo_ / "docs" / "deploy.md") << "# Deploy\n";
  ASSERT_EQ(git("add -A") + git("commit -qm results"), 0);
  ASSERT_NE(head(), commit_);
  const auto r = resume(3);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("3 runs in a row passed beside two trainings, as recorded"),
            std::string::npos)
      << r.output;
}

TEST_F(CtestUnderLoad, RefusesARecordWithAFailedRun) {
  write_record(3, commit_, /*last_exit=*/8);
  const auto r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("holds a failed run"), std::string::npos) << r.output;
}

TEST_F(CtestUnderLoad, RefusesARecordOfTwoCommits) {
  write_record(2, commit_);
  std::ofstream(record_(), std::ios::app)
      << "3\t0\t440\t440\t500\t6.1\t0123456789abcdef0123456789abcdef01234567\tx\tx\n";
  const auto r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("runs of more than one commit"), std::string::npos) << r.output;
}

TEST_F(CtestUnderLoad, RefusesACommitThatIsNotInTheRepository) {
  write_record(2, "0123456789abcdef0123456789abcdef01234567");
  const auto r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("is not a commit of this repository"), std::string::npos) << r.output;
}

// Code changed since the series' commit, committed, uncommitted or in a new file, or a page a
// test reads: the runs recorded tested other code.
TEST_F(CtestUnderLoad, RefusesACheckoutWhoseCodeDiffersFromTheSeriesCommit) {
  write_record(2, commit_);
  std::ofstream(repo_ / "code.cpp", std::ios::app) << "// changed\n";
  auto r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("code differs from " + commit_ + "'s: code.cpp"), std::string::npos)
      << r.output;

  ASSERT_EQ(git("checkout -q -- code.cpp"), 0);
  std::ofstream(repo_ / "new.cpp") << "int f();\n";
  r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("new.cpp"), std::string::npos) << r.output;

  fs::remove(repo_ / "new.cpp");
  std::ofstream(repo_ / "docs" / "formats.md") << "# Formats\n";  // its examples are tested
  r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("docs/formats.md"), std::string::npos) << r.output;

  fs::remove(repo_ / "docs" / "formats.md");
  std::ofstream(repo_ / "code.cpp", std::ios::app) << "// changed\n";
  ASSERT_EQ(git("commit -qam code"), 0);
  r = resume(20);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("code.cpp"), std::string::npos) << r.output;
}

}  // namespace
