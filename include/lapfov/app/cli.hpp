#pragma once
// Shared plumbing for the thin executables: YAML config files for CLI11 (flags override the
// file), path-valued options, a main() wrapper that turns any error into one clear line and an
// exit code.
//
// Exit codes, every executable: 0 success; 2 bad input or usage (unknown flag or config key,
// missing or malformed file, a value out of range: nothing was done); 1 a run-time failure after
// the input was accepted (a model that fails to run, a full disk, a lost robot link).
//
// Paths: a relative path on the command line is relative to the current folder; one in a
// --config file relative to that file's folder; the relative default of an input option
// (`weights/seg_phantom.pt`) relative to data_dir() (and then written relative to the current
// folder when it lies below it, so that a run from the repository logs `weights/...`). See
// mark_paths.
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace lapfov::app {

/// What a path-valued option names: decides what its relative default is relative to.
enum class PathRole {
  kRead,   ///< a file or folder the tool reads: a relative default lies under data_dir()
  kWrite,  ///< what the tool writes: a relative default stays relative to the current folder
};

/// Reads a flat (or one-level nested) YAML map as CLI11 config: key `learning_rate` (or
/// `learning-rate`) sets `--learning-rate`; nested `train: {epochs: 3}` sets `--train-epochs`,
/// except that a map under a subcommand's name sets that subcommand's options; a YAML list
/// becomes a multi-value option. A key that names no option is refused with the file, the line
/// and the closest valid key; relative values of path options (mark_paths) are resolved against
/// the file's folder.
class YamlConfig : public CLI::Config {
 public:
  YamlConfig(const CLI::App* app, const CLI::Option* config_option)
      : app_(app), config_option_(config_option) {}
  std::string to_config(const CLI::App* app, bool default_also, bool write_description,
                        std::string prefix) const override;
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;

  void mark_path(const CLI::Option* opt, PathRole role) { paths_[opt] = role; }
  const std::map<const CLI::Option*, PathRole>& paths() const { return paths_; }

 private:
  const CLI::App* app_;
  const CLI::Option* config_option_;
  std::map<const CLI::Option*, PathRole> paths_;
};

/// Adds `--config FILE` (YAML, one file) to `app`; its values are defaults that flags override.
/// Every option added afterwards shows its default in --help. Call before adding options.
void add_config_option(CLI::App& app);

/// Marks the named options of `app` (string or list options, added before; e.g. {"--input",
/// "--seg-model"}) as paths with `role`; see the header comment for how relative values resolve.
/// `app` is the tool's app or one of its subcommands; needs add_config_option on the tool's app.
/// A name that is not an option of `app` is a programming error (std::logic_error).
void mark_paths(CLI::App& app, PathRole role, const std::vector<std::string>& names);

/// The folder relative input defaults resolve against: $LAPFOV_DATA_DIR when set and non-empty,
/// else the repository the tools were built from (it holds weights/, configs/, data/).
std::filesystem::path data_dir();

/// `path` as seen from `base`, lexically normalised (`configs/../weights/a.pt` is
/// `weights/a.pt`); unchanged when empty or absolute or when `base` is empty.
std::string resolve_path(const std::filesystem::path& base, const std::string& path);

/// Refuses (std::invalid_argument: exit 2) an output path whose folder does not exist, naming
/// the flag, so that a typo fails before any work. An empty path or a bare file name passes.
void require_parent_folder(const std::string& flag, const std::string& path);

/// Silences OpenCV's and FFmpeg's own logging for this process, so a tool that opens videos
/// reports failures in its one line instead of under decoder chatter. Call first in main().
void silence_video_decoder_logs();

/// Makes a write to a socket or pipe whose reader is gone fail with EPIPE instead of killing the
/// process (SIGPIPE ignored, as the Python interpreter does at start-up): a data-parallel trainer
/// whose peer rank died then gets Gloo's error, and says so in its one line. Call first in main().
void ignore_broken_pipes();

/// Parses argv (config file included), resolves the relative defaults of input paths, runs
/// `body`, and maps failures to the exit codes above: CLI11 parse errors and
/// std::invalid_argument (data::DataError among them) give 2, any other exception 1. Errors
/// print as a single line "<program>: error: <message>".
int run_main(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

}  // namespace lapfov::app
