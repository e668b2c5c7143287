#pragma once
// main() of a thin executable in one call: the program's name and description, a function that
// registers its options on an `Options` struct, and a function that runs it.
//
// \code
//   int main(int argc, char** argv) {
//     return lapfov::app::tool_main<Options>(argc, argv, {"eval_seg", kAbout}, add_options, run);
//   }
// \endcode
#include <string>
#include <utility>

#include <CLI/CLI.hpp>

#include "lapfov/app/cli.hpp"

namespace lapfov::app {

/// What `--help` says first: the program name and its description.
struct ToolInfo {
  const char* name;
  const char* about;
};

/// `--threads` (LibTorch intra-op threads; 0 leaves LibTorch's default) and, for a tool that can
/// run on a GPU, `--device` (cpu | cuda[:N]): the same flags and meaning in every executable.
inline void add_compute_options(CLI::App& app, int& threads, std::string* device = nullptr) {
  app.add_option("--threads", threads, "LibTorch intra-op threads (0 = LibTorch default)");
  if (device) app.add_option("--device", *device, "cpu | cuda[:N]");
}

/// `--exported-graph`: an evaluation tool runs the models' TorchScript graphs as exported instead
/// of frozen and optimized for inference as deploy serves them (perception::GraphMode): the same
/// function to float rounding, and this is how that is checked on a data set.
inline void add_exported_graph_flag(CLI::App& app, bool& exported) {
  app.add_flag("--exported-graph", exported,
               "run the graphs as exported (default: frozen and optimized for inference, as "
               "deploy serves them)");
}

/// `--resume` / `--no-resume` of a trainer that checkpoints into its output folder: continue from
/// the checkpoint there if there is one (the default), or delete it and start over.
inline void add_resume_flag(CLI::App& app, bool& resume) {
  app.add_flag("--resume,!--no-resume", resume,
               "continue from the checkpoint in OUT if there is one (default); --no-resume "
               "deletes it and starts over");
}

/// Silences video-decoder logging, builds the CLI with `--config` (YAML) and every option's
/// default shown, calls `add_options(app, options)`, parses, and returns `run(options)` through
/// run_main's error convention (0 success, 1 run-time failure, 2 bad input/usage).
template <class Options, class AddOptions, class Run>
int tool_main(int argc, char** argv, const ToolInfo& info, AddOptions&& add_options, Run&& run) {
  silence_video_decoder_logs();
  CLI::App app{info.about, info.name};
  add_config_option(app);
  Options options;
  std::forward<AddOptions>(add_options)(app, options);
  return run_main(app, argc, argv, [&] { return std::forward<Run>(run)(options); });
}

}  // namespace lapfov::app
