// Forward pass of the exported tip segmenter (TorchScript, C++), one image 3x256x320, one thread.
// Model: $LAPFOV_SEG_MODEL or weights/seg_phantom.pt. bench/bench_seg.sh compares it with the same
// weights under PyTorch eager in Python, in the same run.
#include <cstdlib>

#include <benchmark/benchmark.h>

#include "lapfov/perception/model_io.hpp"

namespace {

std::string model_path() {
  const char* env = std::getenv("LAPFOV_SEG_MODEL");
  return env ? env : std::string(LAPFOV_SOURCE_DIR) + "/weights/seg_phantom.pt";
}

void BM_SegTorchScriptForward(benchmark::State& state) {
  torch::set_num_threads(static_cast<int>(state.range(0)));
  lapfov::perception::ModelCard card;
  torch::jit::Module m = lapfov::perception::load_torchscript(model_path(), torch::kCPU, &card);
  torch::InferenceMode guard;
  const torch::Tensor x = torch::rand({1, 3, card.input_height, card.input_width});
  for (int i = 0; i < 3; ++i) m.forward({x});  // warm-up (profiling executor)
  for (auto _ : state) benchmark::DoNotOptimize(m.forward({x}).toTensor().data_ptr());
  state.SetLabel(std::to_string(card.input_width) + "x" + std::to_string(card.input_height));
}
BENCHMARK(BM_SegTorchScriptForward)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
