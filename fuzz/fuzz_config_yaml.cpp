// libFuzzer target: the YAML config files of every tool (app::add_config_option, read through
// app::YamlConfig), on arbitrary file bytes. The app has one option of each kind the tools use
// (number with a range check, text, flag, list, input path, a subcommand's option), as tool_main
// builds them. What a malformed file may do is fail the parse with CLI11's error (run_main turns it
// into exit 2); anything else escaping would escape run_main too.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "fuzz_input.hpp"
#include "lapfov/app/cli.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lapfov::fuzz::InputFile file("config.yaml");
  const std::string& path = file.write(data, size);
  CLI::App app("fuzz_config_yaml");
  lapfov::app::add_config_option(app);
  int epochs = 3;
  double learning_rate = 1e-3;
  std::string out = "out";
  std::string model = "weights/model.pt";
  bool partial = false;
  std::vector<double> limits = {0.1, 0.5};
  std::vector<std::string> inputs;
  app.add_option("--epochs", epochs, "")->check(CLI::Range(1, 1000));
  app.add_option("--learning-rate,--lr", learning_rate, "");
  app.add_option("--out", out, "");
  app.add_option("--model", model, "");
  app.add_flag("--partial", partial, "");
  app.add_option("--limits", limits, "")->expected(2);
  app.add_option("--inputs", inputs, "");
  CLI::App* sub = app.add_subcommand("train", "");
  int batch = 8;
  sub->add_option("--batch", batch, "");
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--model", "--inputs"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
  const std::string prog = "fuzz_config_yaml", flag = "--config";
  std::vector<char*> argv = {const_cast<char*>(prog.c_str()), const_cast<char*>(flag.c_str()),
                             const_cast<char*>(path.c_str())};
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError&) {
    // Refused with one line and exit 2 by run_main.
  }
  return 0;
}
