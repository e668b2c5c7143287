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

/// LibTorch intra-op threads for this process (torch::set_num_threads), for tools that do not
/// include torch headers; 0 leaves LibTorch's default (std::invalid_argument if n < 0).
void set_inference_threads(int n);

/// On a thread of the caller's that will run a network (TipStep's depth thread): give it the
/// process's set_inference_threads count now. LibTorch applies that count to a new thread only at
/// its first parallel operator, and until then OpenMP's per-thread setting, which oneDNN's
/// kernels follow, is the core count.
void adopt_inference_threads();

/// glibc malloc: keep freed blocks of up to 256 MiB (32 MiB where glibc takes no more) in the heap
/// instead of returning them to the kernel (M_MMAP_THRESHOLD and M_TRIM_THRESHOLD fixed). Without
/// it a network whose activations are a few MiB maps fresh pages for them and faults them in on
/// every forward: the 256x320 segmenter took 3x longer per frame (bench/bench_perception.sh). The
/// process keeps its peak working set instead. Process-wide, once, from a front end; a no-op on
/// other C libraries. Returns whether the setting took.
bool keep_inference_memory();

}  // namespace lapfov::perception
