// robodepth_ensemble: combines exported RoboDepth models into one TorchScript file whose depth is
// the geometric mean of the members' (optionally also over each member's mirrored view). The
// result loads wherever a single model does (eval_depth, deploy, DepthPredictor).
#include <iostream>

#include "lapfov/app/cli.hpp"
#include "lapfov/perception/depth_ensemble.hpp"

namespace lp = lapfov::perception;

int main(int argc, char** argv) {
  CLI::App app{
      "Combine exported RoboDepth models (same input size and depth range) into one TorchScript\n"
      "model: depth = geometric mean of the members' depths; with --flip also of their depths on\n"
      "the mirrored image, mirrored back (2 forwards per member). Writes OUT and its model card\n"
      "(members' files, sha256 and training sections).",
      "robodepth_ensemble"};
  lapfov::app::add_config_option(app);
  std::vector<std::string> members;
  std::string out;
  lp::DepthEnsembleOptions o;
  app.add_option("--model", members, "member model (TorchScript + card); repeat or list")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", out, "output TorchScript file (card written beside it)")->required();
  app.add_flag("--flip", o.flip, "also average each member over the left-right mirrored image");
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--model"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
  return lapfov::app::run_main(app, argc, argv, [&]() {
    lp::export_depth_ensemble(members, o, out);
    std::cout << "robodepth_ensemble: " << members.size() << " member(s)"
              << (o.flip ? " with flip" : "") << " -> " << out << "\n";
    return 0;
  });
}
