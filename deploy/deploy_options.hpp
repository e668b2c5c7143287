#pragma once
// deploy's flags, typed (SPEC §9): every front end over runtime::Deployment that reads deploy's
// YAML files takes the same options (deploy, lapfov_ros), so one config file runs either.
#include <string>
#include <vector>

#include "lapfov/runtime/deploy_config.hpp"
#include "servo_report.hpp"

namespace CLI {
class App;
}

namespace lapfov::deploy {

struct DeployOptions : ServoOptions {
  // The loop settings both executables share start at deploy's defaults, which DeployConfig
  // defines (the phantom's motion script, the watchdog that covers the CPU perception latency).
  DeployOptions() { static_cast<runtime::LoopSettings&>(*this) = c; }
  runtime::DeployConfig c;  // the fields the flags set directly
  std::string source = "sim", backend = "sim", perception = "models", depth_source = "model";
  std::string motion = "relocate", depth_rule = "fixed", tip_mode = "largest", clock = "wall";
  std::string out_dir = "out/deploy";
  std::string calibration;
  std::vector<double> target_px;
  std::vector<std::string> inject;
  bool quiet = false;
};

/// Registers every deploy flag on `app`, bound to `o` (after app::add_config_option).
void add_deploy_options(CLI::App& app, DeployOptions& o);
/// The typed run config of the options; throws std::invalid_argument / data::DataError on a bad
/// value or calibration file.
runtime::DeployConfig to_deploy_config(const DeployOptions& o);

}  // namespace lapfov::deploy
