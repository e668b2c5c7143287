// Frame reads from a sequence file as train_robodepth makes them: random frames across all
// sequences (its 512-frame cache rarely hits on 96 x 30 frames). Each label field is its own
// gzip-compressed dataset, so read_frame's cost depends on which fields it decodes:
//   all            every field (what --tool-weight training read before data::FrameFields)
//   tool_mask_only the image and the tool mask (what it reads now, data::FrameFields)
//   image_only     the image alone (training without the tool weight)
// measured in the same run on the same frames. The file is a real sequence file, e.g. one that
// synth_phantom sequences wrote:
//   export LAPFOV_BENCH_SEQUENCES=runs/depth4/phantom_train96.h5
//   build/bin/bench_data --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "lapfov/data/sequence.hpp"

namespace {

using lapfov::data::FrameFields;

void read_frames(benchmark::State& state, FrameFields fields) {
  const char* path = std::getenv("LAPFOV_BENCH_SEQUENCES");
  if (!path) {
    state.SkipWithError("set LAPFOV_BENCH_SEQUENCES to a sequence file (synth_phantom sequences)");
    return;
  }
  std::unique_ptr<lapfov::data::SequenceFile> file;
  try {
    file = std::make_unique<lapfov::data::SequenceFile>(path);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  std::vector<std::pair<std::string, int>> frames;
  for (const auto& name : file->names())
    for (int i = 0; i < file->meta(name).num_frames; ++i) frames.emplace_back(name, i);
  std::mt19937 rng(7);  // the same order for every variant
  std::shuffle(frames.begin(), frames.end(), rng);
  size_t k = 0;
  for (auto _ : state) {
    const auto& [name, i] = frames[k++ % frames.size()];
    auto fr = file->read_frame(name, i, fields);
    benchmark::DoNotOptimize(fr.image.data);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ReadAll(benchmark::State& s) {
  read_frames(s, FrameFields::all());
}
void BM_ReadToolMaskOnly(benchmark::State& s) {
  read_frames(s, FrameFields::tool_mask_only());
}
void BM_ReadImageOnly(benchmark::State& s) {
  read_frames(s, FrameFields::image_only());
}
BENCHMARK(BM_ReadAll)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadToolMaskOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadImageOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
