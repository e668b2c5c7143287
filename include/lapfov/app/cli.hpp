#pragma once
// Shared plumbing for the thin executables: YAML config files for CLI11 (flags override the
// file), a main() wrapper that turns any error into one clear line and a non-zero exit code.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace lapfov::app {

/// Reads a flat (or one-level nested) YAML map as CLI11 config: key `learning_rate` (or
/// `learning-rate`) sets `--learning-rate`; nested `train: {epochs: 3}` sets `--train-epochs`;
/// a YAML list becomes a multi-value option.
class YamlConfig : public CLI::Config {
 public:
  std::string to_config(const CLI::App* app, bool default_also, bool write_description,
                        std::string prefix) const override;
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;
};

/// Adds `--config FILE` (YAML) to `app`; its values are defaults that flags override. Every
/// option added afterwards shows its default in --help. Call before adding options.
void add_config_option(CLI::App& app);

/// Silences OpenCV's and FFmpeg's own logging for this process, so a tool that opens videos
/// reports failures in its one line instead of under decoder chatter. Call first in main().
void silence_video_decoder_logs();

/// Parses argv, runs `body`, and maps failures to exit codes: 0 success, 1 runtime failure,
/// 2 bad input/usage. Errors print as a single line "<program>: error: <message>".
int run_main(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

}  // namespace lapfov::app
