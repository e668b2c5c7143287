#include "lapfov/app/cli.hpp"

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <opencv2/core/utils/logger.hpp>

#include "lapfov/core/spelling.hpp"

#ifndef LAPFOV_DEFAULT_DATA_DIR
#error "LAPFOV_DEFAULT_DATA_DIR (the repository) is set by src/app/CMakeLists.txt"
#endif

namespace fs = std::filesystem;

namespace lapfov::app {

namespace {
std::string to_flag_name(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

bool is_config_key(const CLI::Option* opt) {
  if (opt == nullptr || !opt->get_configurable() || opt->get_lnames().empty()) return false;
  const std::string& name = opt->get_lnames().front();
  return name != "help" && name != "config";
}

// The keys a config file may set in `app`: its options' long names (and, at the top level, the
// names of its subcommands, whose maps set their options).
std::vector<std::string> valid_keys(const CLI::App* app, bool with_subcommands) {
  std::vector<std::string> keys;
  for (const CLI::Option* opt : app->get_options())
    if (is_config_key(opt))
      for (const std::string& n : opt->get_lnames()) keys.push_back(n);
  if (with_subcommands)
    for (const CLI::App* sub : app->get_subcommands([](const CLI::App*) { return true; }))
      keys.push_back(sub->get_name());
  return keys;
}

// One config file being read: where it is (for messages and relative paths) and what it sets.
struct ConfigReader {
  const std::string& file;
  const std::map<const CLI::Option*, PathRole>& paths;
  std::vector<CLI::ConfigItem> items;

  // `key` is the flag name of `node` in `app` so far ("train-epochs"); `shown` as the user wrote
  // it.
  void read(const YAML::Node& node, const CLI::App* app, const std::vector<std::string>& parents,
            const std::string& key, const std::string& shown, int line) {
    if (node.IsMap()) {
      for (const auto& kv : node) {
        const std::string k = kv.first.as<std::string>();
        const int l = kv.first.Mark().line + 1;
        const CLI::App* sub = nullptr;
        if (key.empty() && parents.empty() && kv.second.IsMap())
          for (const CLI::App* s : app->get_subcommands([](const CLI::App*) { return true; }))
            if (s->get_name() == to_flag_name(k)) sub = s;
        if (sub != nullptr) {
          read(kv.second, sub, {sub->get_name()}, "", k + ".", l);
        } else {
          read(kv.second, app, parents, key.empty() ? to_flag_name(k) : key + "-" + to_flag_name(k),
               shown.empty() || shown.back() == '.' ? shown + k : shown + "." + k, l);
        }
      }
      return;
    }
    const CLI::Option* opt = app->get_option_no_throw("--" + key);
    if (!is_config_key(opt)) {
      std::string best = core::closest_name(key, valid_keys(app, parents.empty()));
      std::string hint = " (see --help)";
      if (!best.empty()) {
        const std::string flag = "--" + best;
        if (shown.find('_') != std::string::npos) std::replace(best.begin(), best.end(), '-', '_');
        hint = "; did you mean '" + best + "' (" + flag + ")?";
      }
      throw CLI::ConfigError(file + ":" + std::to_string(line) + ": unknown key '" + shown + "'" +
                             hint);
    }
    if (node.IsNull()) return;  // keep the default
    CLI::ConfigItem item;
    item.parents = parents;
    item.name = key;
    if (node.IsSequence()) {
      for (const auto& e : node) item.inputs.push_back(e.as<std::string>());
    } else {
      item.inputs.push_back(node.as<std::string>());
    }
    if (paths.count(opt) != 0) {
      const fs::path dir = fs::path(file).parent_path();
      for (std::string& v : item.inputs) v = resolve_path(dir, v);
    }
    items.push_back(std::move(item));
  }
};

// `path` relative to the current folder when it lies below it (run from the repository, a
// default stays `weights/seg_phantom.pt` in logs and cards), else as it is.
std::string shortest_form(const std::string& path) {
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (ec || !fs::path(path).is_absolute()) return path;
  const fs::path rel = fs::path(path).lexically_relative(cwd);
  if (rel.empty() || *rel.begin() == "..") return path;
  return rel.string();
}

// Relative defaults of input paths (not set on the command line nor in the config) name files
// under data_dir(); applied to `app` and its subcommands.
void resolve_read_defaults(CLI::App& app, const YamlConfig& cfg) {
  for (CLI::Option* opt : app.get_options([](CLI::Option*) { return true; })) {
    const auto it = cfg.paths().find(opt);
    if (it == cfg.paths().end() || it->second != PathRole::kRead || opt->count() > 0) continue;
    const std::string def = opt->get_default_str();
    if (def.empty() || def.front() == '[' || fs::path(def).is_absolute()) continue;
    opt->add_result(shortest_form(resolve_path(data_dir(), def)));
    opt->run_callback();
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    resolve_read_defaults(*sub, cfg);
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
  const std::string file = config_option_ != nullptr && config_option_->count() > 0
                               ? config_option_->as<std::string>()
                               : std::string("config");
  YAML::Node root;
  try {
    root = YAML::Load(input);
  } catch (const YAML::Exception& e) {
    throw CLI::ConfigError(file + ": invalid YAML: " + e.what());
  }
  if (root.IsNull()) return {};
  if (!root.IsMap()) throw CLI::ConfigError(file + ": the top level of the YAML must be a map");
  ConfigReader reader{file, paths_, {}};
  try {
    reader.read(root, app_, {}, "", "", 1);
  } catch (const YAML::Exception& e) {
    throw CLI::ConfigError(file + ": " + e.what());
  }
  return reader.items;
}

void add_config_option(CLI::App& app) {
  app.option_defaults()->always_capture_default();
  const CLI::Option* config =
      app.set_config("--config", "",
                     "YAML config file (keys: the long flags; paths in it are relative to its "
                     "folder); command-line flags override its values");
  app.config_formatter(std::make_shared<YamlConfig>(&app, config));
  app.allow_config_extras(false);
}

void mark_paths(CLI::App& app, PathRole role, const std::vector<std::string>& names) {
  const auto cfg = std::dynamic_pointer_cast<YamlConfig>(app.get_config_formatter());
  if (!cfg) throw std::logic_error("mark_paths: call add_config_option on the tool's app first");
  for (const std::string& name : names) {
    const CLI::Option* opt = app.get_option_no_throw(name);
    if (opt == nullptr) throw std::logic_error("mark_paths: " + app.get_name() + " has no " + name);
    cfg->mark_path(opt, role);
  }
}

fs::path data_dir() {
  const char* env = std::getenv("LAPFOV_DATA_DIR");
  return env != nullptr && *env != '\0' ? fs::path(env) : fs::path(LAPFOV_DEFAULT_DATA_DIR);
}

std::string resolve_path(const fs::path& base, const std::string& path) {
  if (path.empty() || base.empty() || fs::path(path).is_absolute()) return path;
  return (base / path).lexically_normal().string();
}

void require_parent_folder(const std::string& flag, const std::string& path) {
  if (path.empty()) return;
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !fs::is_directory(parent, ec))
    throw std::invalid_argument(flag + " " + path + ": no such folder " + parent.string());
}

void silence_video_decoder_logs() {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);  // read by OpenCV's FFmpeg backend at first use
}

void ignore_broken_pipes() {
  std::signal(SIGPIPE, SIG_IGN);
}

int run_main(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  const std::string prog = app.get_name();
  try {
    app.parse(argc, argv);
    if (const auto cfg = std::dynamic_pointer_cast<YamlConfig>(app.get_config_formatter()))
      resolve_read_defaults(app, *cfg);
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
