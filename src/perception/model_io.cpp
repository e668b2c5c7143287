#include "lapfov/perception/model_io.hpp"

#include <stdexcept>

#include "lapfov/data/errors.hpp"

#include <torch/csrc/jit/frontend/tracer.h>

namespace lapfov::perception {

std::string torchscript_attr_name(const std::string& nn_name) {
  std::string out;
  out.reserve(nn_name.size() + 8);
  for (char c : nn_name) {
    if (c == '.')
      out += "__";
    else
      out += c;
  }
  return out;
}

torch::jit::Module trace_to_torchscript(
    torch::nn::Module& module, const std::string& type_name, const torch::Tensor& example,
    const std::function<torch::Tensor(const torch::Tensor&)>& forward) {
  torch::jit::Module jm(c10::QualifiedName("__torch__.lapfov." + type_name));
  // The very same tensors are registered so the tracer resolves every parameter use in forward to
  // a `prim::GetAttr` on self instead of baking the values in as constants.
  for (const auto& p : module.named_parameters(/*recurse=*/true))
    jm.register_parameter(torchscript_attr_name(p.key()), p.value(), /*is_buffer=*/false);
  for (const auto& b : module.named_buffers(/*recurse=*/true))
    jm.register_buffer(torchscript_attr_name(b.key()), b.value());

  auto traced_fn = [&](torch::jit::Stack inputs) -> torch::jit::Stack {
    return {forward(inputs.at(0).toTensor())};
  };
  auto no_names = [](const torch::autograd::Variable&) { return std::string(); };
  auto result = torch::jit::tracer::trace({example}, traced_fn, no_names, /*strict=*/true,
                                          /*force_outplace=*/false, &jm);
  std::shared_ptr<torch::jit::Graph> graph = std::get<0>(result)->graph;
  const c10::QualifiedName method_name(*jm.type()->name(), "forward");
  torch::jit::Function* fn = jm._ivalue()->compilation_unit()->create_function(method_name, graph);
  jm.type()->addMethod(fn);
  jm.eval();
  return jm;
}

void load_parameters_from(const torch::jit::Module& src, torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  auto copy = [&](const std::string& name, torch::Tensor& dst) {
    const std::string attr = torchscript_attr_name(name);
    if (!src.hasattr(attr)) throw std::runtime_error("model has no tensor '" + attr + "'");
    const torch::Tensor t = src.attr(attr).toTensor();
    if (t.sizes() != dst.sizes())
      throw std::runtime_error("tensor '" + attr + "' has shape " + c10::str(t.sizes()) +
                               ", expected " + c10::str(dst.sizes()));
    dst.copy_(t);
  };
  for (auto& p : module.named_parameters(true)) copy(p.key(), p.value());
  for (auto& b : module.named_buffers(true)) copy(b.key(), b.value());
}

torch::jit::Module load_torchscript(const std::string& path, const torch::Device& device,
                                    ModelCard* card) {
  ModelCard c = read_verified_card(path);
  torch::jit::Module m;
  try {
    m = torch::jit::load(path, device);
  } catch (const c10::Error& e) {
    throw data::DataError(path +
                          ": not a loadable TorchScript file: " + e.what_without_backtrace());
  }
  m.eval();
  if (card) *card = std::move(c);
  return m;
}

torch::Device parse_device(const std::string& name) {
  torch::Device d(torch::kCPU);
  try {
    d = torch::Device(name);
  } catch (const c10::Error&) {
    throw std::invalid_argument("unknown device '" + name + "' (use cpu or cuda[:N])");
  }
  if (d.is_cuda() && !torch::cuda::is_available())
    throw std::invalid_argument("device '" + name + "' requested but LibTorch sees no CUDA GPU");
  if (!d.is_cpu() && !d.is_cuda())
    throw std::invalid_argument("unsupported device '" + name + "' (use cpu or cuda[:N])");
  return d;
}

torch::jit::Module prepare_for_inference(const torch::jit::Module& module,
                                         const torch::Device& device,
                                         const std::vector<int64_t>& input_shape) {
  torch::jit::Module m = torch::jit::freeze(module);
  if (device.is_cpu()) m = torch::jit::optimize_for_inference(m);
  torch::InferenceMode guard;
  const torch::Tensor zeros = torch::zeros(input_shape, torch::TensorOptions().device(device));
  for (int i = 0; i < 3; ++i) m.forward({zeros});
  return m;
}

}  // namespace lapfov::perception
