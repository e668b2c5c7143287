// The executables' shared plumbing: config keys checked against the flags (file, line and the
// closest key in one line, exit 2), path values resolved by where they come from, exit codes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/run_tool.hpp"
#include "lapfov/app/cli.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/core/spelling.hpp"

namespace fs = std::filesystem;
namespace app = lapfov::app;

namespace {

struct Result {
  int code;
  std::string err;
  bool ran;
};

// A small tool: a sim flag, path flags of both roles, a list flag and a subcommand.
struct Tool {
  CLI::App cli{"test tool", "tool"};
  std::string motion = "relocate", input, model = "weights/model.pt", out = "out/run";
  std::vector<double> ks;
  std::vector<std::string> inputs;
  int frames = 3;
  CLI::App* sub = nullptr;
  std::string sub_out;
  Tool() {
    app::add_config_option(cli);
    cli.add_option("--motion", motion, "motion");
    cli.add_option("--relocate-period", ks, "list");
    cli.add_option("--input", input, "input file");
    cli.add_option("--inputs", inputs, "input files");
    cli.add_option("--seg-model", model, "model");
    cli.add_option("--out", out, "output folder");
    app::mark_paths(cli, app::PathRole::kRead, {"--input", "--inputs", "--seg-model"});
    app::mark_paths(cli, app::PathRole::kWrite, {"--out"});
    sub = cli.add_subcommand("sequences", "a subcommand");
    sub->add_option("--frames", frames, "frames");
    sub->add_option("--out", sub_out, "output file");
    app::mark_paths(*sub, app::PathRole::kWrite, {"--out"});
  }
  Result run(
      std::vector<std::string> args, const std::function<int()>& body = [] { return 0; }) {
    args.insert(args.begin(), "tool");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    bool ran = false;
    testing::internal::CaptureStderr();
    const int code = app::run_main(cli, static_cast<int>(argv.size()), argv.data(), [&] {
      ran = true;
      return body();
    });
    return {code, testing::internal::GetCapturedStderr(), ran};
  }
};

std::size_t lines(const std::string& s) {
  return std::count(s.begin(), s.end(), '\n');
}

class Cli : public lapfov::testing::DirTest {
 protected:
  Cli() : DirTest("lapfov_cli_", {"cfg"}) {}
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return p(name);
  }
  // A fresh Tool given `--config <name>` holding `yaml`: refused before the body runs (exit 2),
  // in one line containing `part`.
  void expect_config_refused(const std::string& name, const std::string& yaml,
                             const std::string& part) {
    Tool t;
    const Result r = t.run({"--config", write(name, yaml)});
    EXPECT_EQ(r.code, 2) << name;
    EXPECT_FALSE(r.ran) << name;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(part), std::string::npos) << r.err;
  }
};

}  // namespace

TEST(Spelling, EditDistanceAndClosestName) {
  using lapfov::core::closest_name;
  using lapfov::core::edit_distance;
  EXPECT_EQ(edit_distance("motoin", "motion"), 2u);  // a swap is two edits
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("Dist", "dist"), 0u);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(closest_name("motoin", {"duration", "motion", "seed"}), "motion");
  EXPECT_EQ(closest_name("distortion", {"K", "dist", "image_size", "T_ee_cam"}), "dist");
  EXPECT_EQ(closest_name("x", {}), "");
}

TEST_F(Cli, UnknownConfigKeyIsOneLineWithFileLineAndClosestKey) {
  expect_config_refused(
      "cfg/run.yaml", "# a comment\nmotion: spiral\nmotoin: static\n",
      p("cfg/run.yaml") + ":3: unknown key 'motoin'; did you mean 'motion' (--motion)?");
  // Underscore keys get an underscore suggestion; nested keys are shown as written.
  expect_config_refused("cfg/b.yaml", "relocate_perod: [1, 2]\n",
                        ":1: unknown key 'relocate_perod'; did you mean 'relocate_period' "
                        "(--relocate-period)?");
  expect_config_refused("cfg/c.yaml", "seg:\n  modle: a.pt\n",
                        ":2: unknown key 'seg.modle'; did you mean 'seg-model'");
  // `config` and `help` are not keys.
  expect_config_refused("cfg/d.yaml", "config: other.yaml\n", "unknown key 'config'");
}

TEST_F(Cli, KnownKeysSetFlagsAndTheCommandLineWins) {
  const std::string cfg =
      write("cfg/run.yaml", "motion: spiral\nrelocate_period: [1.5, 2]\nout: results\n");
  Tool t;
  const Result r = t.run({"--config", cfg, "--out", "mine"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(t.motion, "spiral");
  EXPECT_EQ(t.ks, (std::vector<double>{1.5, 2.0}));
  EXPECT_EQ(t.out, "mine");  // command line: as given, relative to the current folder
}

TEST_F(Cli, SubcommandMapSetsTheSubcommandsFlags) {
  const std::string cfg = write("cfg/run.yaml", "sequences:\n  frames: 7\n  out: s.h5\n");
  Tool t;
  const Result r = t.run({"--config", cfg, "sequences"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(t.frames, 7);
  EXPECT_EQ(t.sub_out, (dir_ / "cfg" / "s.h5").string());
  Tool t2;
  const Result bad =
      t2.run({"--config", write("cfg/bad.yaml", "sequences:\n  frams: 7\n"), "sequences"});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find(":2: unknown key 'sequences.frams'; did you mean 'frames' (--frames)?"),
            std::string::npos)
      << bad.err;
}

TEST_F(Cli, PathsResolveAgainstTheConfigFolderTheDataFolderOrTheCurrentFolder) {
  const std::string cfg =
      write("cfg/run.yaml", "input: ../data/a.h5\ninputs: [b.h5, /abs/c.h5]\nout: results\n");
  Tool t;
  const Result r = t.run({"--config", cfg});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(t.input, (dir_ / "data/a.h5").string());  // ../ of cfg/, normalised
  EXPECT_EQ(t.inputs, (std::vector<std::string>{(dir_ / "cfg" / "b.h5").string(), "/abs/c.h5"}));
  EXPECT_EQ(fs::path(t.out), dir_ / "cfg" / "results");  // outputs too, when in a config
  // Defaults: an input's lies in the data folder, an output's stays in the current folder.
  EXPECT_EQ(fs::absolute(t.model), app::data_dir() / "weights/model.pt");
  Tool d;
  ASSERT_EQ(d.run({}).code, 0);
  EXPECT_EQ(fs::absolute(d.model), app::data_dir() / "weights/model.pt");
  EXPECT_EQ(d.out, "out/run");
  EXPECT_EQ(d.input, "");  // empty: nothing to resolve
  // The command line is relative to the current folder, whatever the role.
  Tool c;
  ASSERT_EQ(c.run({"--seg-model", "my.pt", "--input", "x.h5"}).code, 0);
  EXPECT_EQ(c.model, "my.pt");
  EXPECT_EQ(c.input, "x.h5");
}

TEST(ResolvePath, JoinsAndNormalisesRelativePathsOnly) {
  EXPECT_EQ(app::resolve_path("configs", "../weights/a.pt"), "weights/a.pt");
  EXPECT_EQ(app::resolve_path("configs", "data/x.h5"), "configs/data/x.h5");
  EXPECT_EQ(app::resolve_path("/repo/configs", "../data/x.h5"), "/repo/data/x.h5");
  EXPECT_EQ(app::resolve_path("configs", "/abs/x.h5"), "/abs/x.h5");
  EXPECT_EQ(app::resolve_path("configs", ""), "");
  EXPECT_EQ(app::resolve_path("", "x.h5"), "x.h5");
}

TEST_F(Cli, DataFolderComesFromTheEnvironmentWhenSet) {
  const fs::path built = app::data_dir();
  EXPECT_TRUE(fs::is_directory(built / "configs")) << built;
  EXPECT_TRUE(fs::is_directory(built / "weights")) << built;
  ::setenv("LAPFOV_DATA_DIR", dir_.c_str(), 1);
  Tool t;
  const Result r = t.run({});
  ::unsetenv("LAPFOV_DATA_DIR");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(fs::absolute(t.model), dir_ / "weights/model.pt");
  EXPECT_EQ(app::data_dir(), built);
  // Run from inside the data folder, a default is written relative to the current folder.
  const fs::path here = fs::current_path();
  fs::current_path(built);
  Tool in_repo;
  const Result r2 = in_repo.run({});
  fs::current_path(here);
  ASSERT_EQ(r2.code, 0) << r2.err;
  EXPECT_EQ(in_repo.model, "weights/model.pt");
}

TEST_F(Cli, BadConfigFilesAreOneLineNamingTheFile) {
  expect_config_refused("cfg/broken.yaml", "motion: [spiral\n", "broken.yaml: invalid YAML");
  expect_config_refused("cfg/list.yaml", "- motion\n- spiral\n",
                        "list.yaml: the top level of the YAML must be a map");
  Tool t3;
  const Result missing = t3.run({"--config", (dir_ / "nope.yaml").string()});
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("nope.yaml"), std::string::npos) << missing.err;
  Tool t4;
  const std::string a = write("cfg/a.yaml", "motion: static\n");
  EXPECT_EQ(t4.run({"--config", a, "--config", a}).code, 2);  // one config file per run
  Tool t5;
  const Result empty = t5.run({"--config", write("cfg/empty.yaml", "")});
  EXPECT_EQ(empty.code, 0) << empty.err;
  EXPECT_EQ(t5.motion, "relocate");
}

TEST_F(Cli, ExitCodesFollowTheConvention) {
  Tool ok;
  EXPECT_EQ(ok.run({}, [] { return 0; }).code, 0);
  Tool help;
  EXPECT_EQ(help.run({"--help"}).code, 0);
  Tool flag;
  const Result unknown = flag.run({"--motoin", "spiral"});
  EXPECT_EQ(unknown.code, 2);
  EXPECT_FALSE(unknown.ran);
  Tool bad;
  const Result input =
      bad.run({}, []() -> int { throw std::invalid_argument("x.h5: no such file or folder"); });
  EXPECT_EQ(input.code, 2);
  EXPECT_EQ(input.err, "tool: error: x.h5: no such file or folder\n");
  Tool fail;
  const Result runtime = fail.run({}, []() -> int { throw std::runtime_error("disk full"); });
  EXPECT_EQ(runtime.code, 1);
  EXPECT_EQ(runtime.err, "tool: error: disk full\n");
}

TEST_F(Cli, MarkingAFlagThatDoesNotExistIsAProgrammingError) {
  CLI::App a{"x", "x"};
  EXPECT_THROW(app::mark_paths(a, app::PathRole::kRead, {"--input"}), std::logic_error);
  app::add_config_option(a);
  EXPECT_THROW(app::mark_paths(a, app::PathRole::kRead, {"--input"}), std::logic_error);
}

TEST_F(Cli, OutputFolderMustExist) {
  EXPECT_NO_THROW(app::require_parent_folder("--out", ""));
  EXPECT_NO_THROW(app::require_parent_folder("--out", "file.h5"));
  EXPECT_NO_THROW(app::require_parent_folder("--out", (dir_ / "cfg" / "x.h5").string()));
  try {
    app::require_parent_folder("--out", (dir_ / "nope" / "x.h5").string());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--out " + (dir_ / "nope" / "x.h5").string() +
                                         ": no such folder"),
              std::string::npos)
        << e.what();
  }
}

// A table of option rows registers what one add_option / add_flag per row would: each flag in
// order with its default shown, aliases, a bool as a flag, and values parsed into the variables.
TEST(OptionRows, RegisterTheSameOptionsAsOneCallEach) {
  CLI::App cli{"rows", "rows"};
  app::add_config_option(cli);
  std::string name = "rec000";
  int frames = 120;
  long max_frames = 0;
  unsigned seed = 3;
  double step = 1.0;
  bool quiet = false;
  std::vector<std::string> inputs;
  app::add_option_rows(cli, {{"--name", &name, "sequence name"},
                             {"--frames,--stops", &frames, "stops"},
                             {"--max-frames", &max_frames, "frames at most"},
                             {"--seed", &seed, "seed"},
                             {"--step-mm", &step, "step [mm]"},
                             {"--quiet", &quiet, "no output"},
                             {"--inputs", &inputs, "inputs"}});
  std::vector<std::string> names;
  for (const CLI::Option* o : cli.get_options()) names.push_back(o->get_name());
  const std::vector<std::string> expected = {"--help",    "--config",     "--name",
                                             "--frames",  "--max-frames", "--seed",
                                             "--step-mm", "--quiet",      "--inputs"};
  EXPECT_EQ(names, expected);
  EXPECT_EQ(cli.get_option("--frames")->get_default_str(), "120");
  EXPECT_EQ(cli.get_option("--step-mm")->get_default_str(), "1");
  EXPECT_EQ(cli.get_option("--quiet")->get_expected_max(), 0);  // a flag takes no value
  cli.parse("--name x --stops 4 --max-frames 9 --seed 7 --step-mm 0.5 --quiet --inputs a b", false);
  EXPECT_EQ(name, "x");
  EXPECT_EQ(frames, 4);
  EXPECT_EQ(max_frames, 9);
  EXPECT_EQ(seed, 7u);
  EXPECT_DOUBLE_EQ(step, 0.5);
  EXPECT_TRUE(quiet);
  EXPECT_EQ(inputs, (std::vector<std::string>{"a", "b"}));
  EXPECT_THROW(cli.parse("--frames many", false), CLI::ParseError);
}

// A write to a pipe with no reader fails with EPIPE instead of killing the process (without the
// call this test's process dies of SIGPIPE).
TEST(BrokenPipes, AWriteWithNoReaderFailsWithEpipe) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  app::ignore_broken_pipes();
  errno = 0;
  EXPECT_EQ(::write(fds[1], "x", 1), -1);
  EXPECT_EQ(errno, EPIPE);
  ::close(fds[1]);
}
