#include "lapfov/perception/depth_ensemble.hpp"

#include <sstream>
#include <stdexcept>

#include <torch/script.h>
#include <nlohmann/json.hpp>

#include "lapfov/perception/model_card.hpp"
#include "lapfov/perception/model_io.hpp"

namespace lapfov::perception {

std::string depth_ensemble_forward_source(int members, bool flip) {
  if (members < 1) throw std::invalid_argument("depth ensemble: need at least one member");
  std::ostringstream s;
  s << "def forward(self, x: Tensor) -> Tensor:\n";
  if (flip) s << "    xx = torch.cat([x, torch.flip(x, [3])], 0)\n";
  s << "    s = torch.zeros_like(x[:, :1])\n";
  for (int k = 0; k < members; ++k) {
    if (flip) {
      s << "    y = torch.chunk(self.m" << k << ".forward(xx), 2, 0)\n"
        << "    s = s + torch.log(y[0]) + torch.log(torch.flip(y[1], [3]))\n";
    } else {
      s << "    s = s + torch.log(self.m" << k << ".forward(x))\n";
    }
  }
  s << "    return torch.exp(s / " << (flip ? 2 * members : members) << ".0)\n";
  return s.str();
}

void export_depth_ensemble(const std::vector<std::string>& member_paths,
                           const DepthEnsembleOptions& options, const std::string& out_path) {
  if (member_paths.empty()) throw std::invalid_argument("depth ensemble: no member models given");
  // Everything that can be refused is checked before the file is written.
  nlohmann::json extra = nlohmann::json::parse(
      options.extra_json.empty() ? "{}" : options.extra_json, nullptr, /*allow_exceptions=*/false);
  if (!extra.is_object())
    throw std::invalid_argument("depth ensemble: extra_json must be a JSON object");
  torch::jit::Module ens(c10::QualifiedName("__torch__.lapfov.RoboDepthEnsemble"));
  ModelCard first;
  nlohmann::json members = nlohmann::json::array();
  for (size_t k = 0; k < member_paths.size(); ++k) {
    const std::string& p = member_paths[k];
    ModelCard c;
    torch::jit::Module m = load_torchscript(p, torch::kCPU, &c);
    if (c.kind != "depth")
      throw std::invalid_argument(p + ": model card kind is '" + c.kind + "', expected 'depth'");
    if (k == 0) {
      first = c;
      if (c.input_height <= 0 || c.input_width <= 0)
        throw std::invalid_argument(p + ": model card lacks input_height/input_width");
    } else if (c.input_height != first.input_height || c.input_width != first.input_width ||
               c.dmin_m != first.dmin_m || c.dmax_m != first.dmax_m) {
      std::ostringstream e;
      e << p << ": input " << c.input_width << "x" << c.input_height << ", depth [" << c.dmin_m
        << ", " << c.dmax_m << "] m does not match " << member_paths[0] << " (" << first.input_width
        << "x" << first.input_height << ", [" << first.dmin_m << ", " << first.dmax_m
        << "] m): ensemble members must share the input contract";
      throw std::invalid_argument(e.str());
    }
    ens.register_module("m" + std::to_string(k), m);
    const auto extra = nlohmann::json::parse(c.extra_json.empty() ? "{}" : c.extra_json);
    nlohmann::json entry = {{"file", p}, {"sha256", c.sha256}, {"architecture", c.architecture}};
    if (extra.contains("training")) entry["training"] = extra["training"];
    members.push_back(std::move(entry));
  }
  ens.define(depth_ensemble_forward_source(static_cast<int>(member_paths.size()), options.flip));
  ens.eval();
  try {
    ens.save(out_path);
  } catch (const c10::Error& e) {
    throw std::runtime_error(out_path +
                             ": cannot write the ensemble: " + e.what_without_backtrace());
  }

  ModelCard card;
  card.kind = "depth";
  card.architecture = "robodepth_ensemble";
  card.input_height = first.input_height;
  card.input_width = first.input_width;
  card.dmin_m = first.dmin_m;
  card.dmax_m = first.dmax_m;
  extra["ensemble"] = {{"combine", "geometric mean of the depths"},
                       {"flip", options.flip},
                       {"forwards_per_image", options.flip ? 2 * members.size() : members.size()},
                       {"members", members}};
  card.extra_json = extra.dump();
  write_model_card(out_path, card);
}

}  // namespace lapfov::perception
