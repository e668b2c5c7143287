#include "lapfov/app/cli.hpp"

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <opencv2/core/utils/logger.hpp>

namespace lapfov::app {

namespace {
std::string to_flag_name(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

void flatten(const YAML::Node& node, const std::string& prefix, std::vector<CLI::ConfigItem>& out) {
  for (const auto& kv : node) {
    const std::string key = prefix.empty()
                                ? to_flag_name(kv.first.as<std::string>())
                                : prefix + "-" + to_flag_name(kv.first.as<std::string>());
    const YAML::Node& v = kv.second;
    if (v.IsMap()) {
      flatten(v, key, out);
      continue;
    }
    CLI::ConfigItem item;
    item.name = key;
    if (v.IsSequence()) {
      for (const auto& e : v) item.inputs.push_back(e.as<std::string>());
    } else if (v.IsScalar()) {
      item.inputs.push_back(v.as<std::string>());
    } else {
      continue;  // null: keep the default
    }
    out.push_back(std::move(item));
  }
}
}  // namespace

std::string YamlConfig::to_config(const CLI::App* app, bool default_also, bool, std::string) const {
  std::ostringstream os;
  for (const CLI::Option* opt : app->get_options()) {
    if (opt->get_lnames().empty() || opt->get_configurable() == false) continue;
    const std::string name = opt->get_lnames().front();
    if (name == "help" || name == "config") continue;
    std::string value = opt->as<std::string>();
    if (value.empty() && default_also) value = opt->get_default_str();
    if (!value.empty()) os << name << ": " << value << "\n";
  }
  return os.str();
}

std::vector<CLI::ConfigItem> YamlConfig::from_config(std::istream& input) const {
  YAML::Node root;
  try {
    root = YAML::Load(input);
  } catch (const YAML::Exception& e) {
    throw CLI::ConversionError("config", std::string("invalid YAML: ") + e.what());
  }
  std::vector<CLI::ConfigItem> items;
  if (root.IsNull()) return items;
  if (!root.IsMap()) throw CLI::ConversionError("config", "top level of the YAML must be a map");
  flatten(root, "", items);
  return items;
}

void add_config_option(CLI::App& app) {
  app.option_defaults()->always_capture_default();
  app.config_formatter(std::make_shared<YamlConfig>());
  app.set_config("--config", "", "YAML config file; command-line flags override its values");
  app.allow_config_extras(false);
}

void silence_video_decoder_logs() {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);  // read by OpenCV's FFmpeg backend at first use
}

int run_main(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  const std::string prog = app.get_name();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << prog << ": error: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    return body();
  } catch (const std::invalid_argument& e) {
    std::cerr << prog << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << prog << ": error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace lapfov::app
