#pragma once
// TorchScript export and verified loading (SPEC §3), shared by the segmentation and depth parts.
//
// Export uses LibTorch's C++ tracer: the torch::nn module's parameters and buffers are registered
// (same tensors, flattened names) on a fresh torch::jit::Module, its forward is traced with that
// module as `self`, and the traced graph becomes the module's `forward` method through its
// compilation unit. The saved file holds graph + weights only, so it loads with torch::jit::load
// and with PyTorch's torch.jit.load without any of our classes.
//
//   auto jm = lapfov::perception::trace_to_torchscript(*net, "UNet11", example,
//       [&](const torch::Tensor& x) { return net->forward(x); });
//   jm.save("weights/seg_phantom.pt");
//   lapfov::perception::write_model_card("weights/seg_phantom.pt", card);
//   torch::jit::Module back = lapfov::perception::load_torchscript("weights/seg_phantom.pt");
#include <functional>
#include <string>
#include <vector>

#include <torch/script.h>
#include <torch/torch.h>

#include "lapfov/perception/model_card.hpp"

namespace lapfov::perception {

/// "dec5.conv_relu.conv.weight" -> "dec5__conv_relu__conv__weight" (TorchScript attribute names
/// cannot contain dots).
std::string torchscript_attr_name(const std::string& nn_name);

/// Traces `forward(example)` into a TorchScript module of type `__torch__.lapfov.<type_name>`
/// whose attributes are `module`'s parameters and buffers. Put `module` in eval() first. Only
/// tensor operations are recorded: anything computed from a tensor's size in C++ is baked in as a
/// constant, so forward must not branch on or compute with input sizes.
torch::jit::Module trace_to_torchscript(
    torch::nn::Module& module, const std::string& type_name, const torch::Tensor& example,
    const std::function<torch::Tensor(const torch::Tensor&)>& forward);

/// Copies parameters and buffers from an exported module into `module` by name (the inverse of
/// the export naming), e.g. to fine-tune from a committed model. Throws std::runtime_error naming
/// the first missing or mis-shaped tensor.
void load_parameters_from(const torch::jit::Module& src, torch::nn::Module& module);

/// Verifies `path` against its model card (sha256) and loads it onto `device` in eval mode.
/// Throws std::runtime_error on a missing card, a hash mismatch or an unloadable file.
torch::jit::Module load_torchscript(const std::string& path,
                                    const torch::Device& device = torch::kCPU,
                                    ModelCard* card = nullptr);

/// "cpu" / "cuda" / "cuda:1" -> Device; throws std::invalid_argument for an unknown device or
/// cuda when LibTorch has no usable GPU.
torch::Device parse_device(const std::string& name);

/// `module` (from load_torchscript, in eval mode) made ready to serve frames of `input_shape`
/// ([1, 3, H, W]) on `device`: frozen (weights folded into the graph as constants) and, on the
/// CPU, passed through `torch::jit::optimize_for_inference` (conv/BN folding, oneDNN weights
/// reordered once at load instead of at every call, activations kept in oneDNN's layout), then
/// run three times on zeros so the profiling executor's optimized plan exists before the first
/// real frame. Outputs agree with the exported graph to float rounding (tests/runtime/
/// test_inference.cpp); bench/bench_perception.sh times both. Training and export never see this
/// module.
torch::jit::Module prepare_for_inference(const torch::jit::Module& module,
                                         const torch::Device& device,
                                         const std::vector<int64_t>& input_shape);

}  // namespace lapfov::perception
