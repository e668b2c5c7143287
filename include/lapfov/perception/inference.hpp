#pragma once
// Process-wide settings for serving the exported models, and how their graphs run. No LibTorch in
// this header: the front ends (deploy, lapfov_ros, the eval tools) call these without torch.
//
//   lapfov::perception::set_inference_threads(1);
//   lapfov::perception::keep_inference_memory();
//   auto seg = lapfov::perception::SegmentationModel::load(path, "cpu", GraphMode::kOptimized);

namespace lapfov::perception {

/// How an exported TorchScript graph runs: as exported (the graph that was traced and tested at
/// export), or frozen and optimized for inference (model_io.hpp: prepare_for_inference). Both
/// compute the same function to float rounding; the optimized one is faster on the CPU.
enum class GraphMode { kOptimized, kAsExported };

/// The mode a tool's `--exported-graph` flag selects (app::add_exported_graph_flag).
constexpr GraphMode graph_mode(bool exported) {
  return exported ? GraphMode::kAsExported : GraphMode::kOptimized;
}
/// "optimized" | "as exported": how reports name the graph that ran.
constexpr const char* graph_name(GraphMode g) {
  return g == GraphMode::kAsExported ? "as exported" : "optimized";
}

/// LibTorch intra-op threads for this process (torch::set_num_threads), for tools that do not
/// include torch headers; 0 leaves LibTorch's default (std::invalid_argument if n < 0).
void set_inference_threads(int n);

/// On a thread of the caller's that will run a network (TipStep's depth thread): give it the
/// process's set_inference_threads count now. LibTorch applies that count to a new thread only at
/// its first parallel operator, and until then OpenMP's per-thread setting, which oneDNN's
/// kernels follow, is the core count.
void adopt_inference_threads();

/// glibc malloc: keep freed blocks of up to 256 MiB (32 MiB where glibc takes no more) in the heap
/// instead of giving them back to the kernel (M_MMAP_THRESHOLD and M_TRIM_THRESHOLD fixed; fixing
/// either also stops glibc adjusting both). Under glibc's own adjustment, the top of the heap above
/// twice the largest block freed so far is trimmed after a forward and faulted back in on the
/// next, and larger blocks are mapped afresh: at 256x320 the shipped segmenter spent half or more
/// of its time there (docs/RESULTS.md §17, bench/bench_seg_eager.py). The process keeps its peak
/// working set instead. Process-wide, once, from a front end; a no-op on other C libraries.
/// Returns whether the setting took.
bool keep_inference_memory();

}  // namespace lapfov::perception
