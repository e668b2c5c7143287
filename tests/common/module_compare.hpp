#pragma once
// The relative difference between the weights of two TorchScript files of one architecture, for
// the equivalence tests of the trainers (data-parallel against one process).
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

#include <torch/script.h>

namespace lapfov::testing {

struct WeightDifference {
  double global = 0;       ///< ||a - b|| / ||a|| over every parameter and buffer together
  double worst = 0;        ///< the largest per-tensor ||a - b|| / max(||a||, 1e-3)
  std::string worst_name;  ///< its name
  int tensors = 0;
};

inline WeightDifference weight_difference(const std::string& path_a, const std::string& path_b) {
  auto a = torch::jit::load(path_a), b = torch::jit::load(path_b);
  std::map<std::string, torch::Tensor> tb;
  for (const auto& p : b.named_parameters()) tb[p.name] = p.value;
  for (const auto& p : b.named_buffers()) tb[p.name] = p.value;
  WeightDifference d;
  double diff2 = 0, norm2 = 0;
  auto add = [&](const std::string& name, const torch::Tensor& x) {
    const auto it = tb.find(name);
    if (it == tb.end() || !it->second.sizes().equals(x.sizes()))
      throw std::runtime_error("weight_difference: " + name + " differs in presence or shape");
    const auto xa = x.to(torch::kFloat64), xb = it->second.to(torch::kFloat64);
    const double dn = (xa - xb).norm().item<double>(), an = xa.norm().item<double>();
    diff2 += dn * dn;
    norm2 += an * an;
    const double rel = dn / std::max(an, 1e-3);
    if (rel >= d.worst) d.worst = rel, d.worst_name = name;
    ++d.tensors;
  };
  for (const auto& p : a.named_parameters()) add(p.name, p.value);
  for (const auto& p : a.named_buffers())
    if (p.value.is_floating_point()) add(p.name, p.value);
  d.global = std::sqrt(diff2 / std::max(norm2, 1e-300));
  return d;
}

}  // namespace lapfov::testing
