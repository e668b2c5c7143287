// The whole perception step of `deploy` (tip mask -> tracked tip -> depth at the tip) and its two
// networks, per frame, over rendered phantom frames, one LibTorch intra-op thread: the graphs as
// exported against the graphs deploy serves (frozen, optimize_for_inference), and the step with
// the depth network after the segmenter against beside it. Variants alternate frame by frame, so
// they share the machine's noise. bench/bench_perception.sh runs it with and without
// keep_inference_memory and next to the same weights in PyTorch eager (Python), in one run.
//
//   bench_perception [--frames 60] [--repeat 3] [--keep-memory 1] [--dump frames.rgb]
//   bench_perception --frames 300 --repeat 0 --step-mm 0.05 --dump frames.rgb   (frames only)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "lapfov/app/tool_main.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/inference.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/runtime/tip_step.hpp"
#include "phantom_frames.hpp"

namespace {

using lapfov::perception::GraphMode;
namespace lp = lapfov::perception;

struct Options {
  std::string seg_model = LAPFOV_SOURCE_DIR "/weights/seg_phantom.pt";
  std::string depth_model = LAPFOV_SOURCE_DIR "/weights/robodepth_phantom.pt";
  int frames = 60;
  int repeat = 3;
  double step_mm = 0.5;
  bool keep_memory = true;
  std::string dump;
};

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double i = (static_cast<double>(v.size()) - 1.0) * p;
  const auto lo = static_cast<std::size_t>(i);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (i - static_cast<double>(lo));
}

int run(const Options& o) {
  if (o.frames < 1 || o.repeat < 0)
    throw std::invalid_argument("--frames must be >= 1 and --repeat >= 0");
  lp::set_inference_threads(1);
  const bool kept = o.keep_memory && lp::keep_inference_memory();
  const lapfov::test::PhantomFrames p =
      lapfov::test::sliding_phantom_frames(o.frames, 15.0, 1e-3 * o.step_mm);
  if (!o.dump.empty()) {  // raw RGB, frame after frame, for bench_perception_eager.py
    std::ofstream out(o.dump, std::ios::binary);
    for (const auto& f : p.frames)
      out.write(reinterpret_cast<const char*>(f.rgb.data),
                static_cast<std::streamsize>(f.rgb.total() * 3));
    if (!out) throw std::runtime_error("--dump " + o.dump + ": cannot write");
  }
  if (o.repeat == 0) return 0;
  const auto seg_a = lp::SegmentationModel::load(o.seg_model, "cpu", GraphMode::kAsExported);
  const auto seg_o = lp::SegmentationModel::load(o.seg_model, "cpu", GraphMode::kOptimized);
  const lp::DepthPredictor depth_a(o.depth_model, "cpu", GraphMode::kAsExported);
  const lp::DepthPredictor depth_o(o.depth_model, "cpu", GraphMode::kOptimized);
  const cv::Size size(p.cam.width, p.cam.height);
  lapfov::runtime::TipStepOptions so = lapfov::runtime::TipStepOptions::online(40.0, size);
  lapfov::runtime::TipStep step_o(so, &seg_o, &depth_o);  // what deploy runs
  so.concurrent_depth = false;
  lapfov::runtime::TipStep step_a(so, &seg_a, &depth_a);  // the exported graphs, one after another
  int found = 0;
  std::vector<std::pair<std::string, std::function<void(const lapfov::data::SourceFrame&)>>>
      variants{
          {"segmenter, as exported", [&](const auto& f) { seg_a.predict_mask(f.rgb); }},
          {"segmenter, optimized", [&](const auto& f) { seg_o.predict_mask(f.rgb); }},
          {"depth, as exported", [&](const auto& f) { depth_a.predict(f.rgb); }},
          {"depth, optimized", [&](const auto& f) { depth_o.predict(f.rgb); }},
          {"step, as exported, depth after the segmenter",
           [&](const auto& f) { step_a.process(f); }},
          {"step, optimized, depth beside the segmenter",
           [&](const auto& f) { found += step_o.process(f).found; }},
      };
  std::map<std::string, std::vector<double>> ms;
  for (const auto& f : p.frames)  // warm-up
    for (const auto& [name, fn] : variants) fn(f);
  found = 0;
  for (int r = 0; r < o.repeat; ++r)
    for (const auto& f : p.frames)
      for (const auto& [name, fn] : variants) {
        const auto t0 = std::chrono::steady_clock::now();
        fn(f);
        ms[name].push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
      }
  std::printf(
      "{\"keep_inference_memory\": %s, \"frames\": %d, \"repeat\": %d, \"tips_found\": %d, "
      "\"width\": %d, \"height\": %d, \"variants\": {",
      kept ? "true" : "false", o.frames, o.repeat, found, size.width, size.height);
  const char* sep = "";
  for (const auto& [name, fn] : variants) {
    std::printf("%s\"%s\": {\"p50_ms\": %.3f, \"p95_ms\": %.3f}", sep, name.c_str(),
                percentile(ms[name], 0.5), percentile(ms[name], 0.95));
    sep = ", ";
  }
  std::printf("}}\n");
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  app.add_option("--seg-model", o.seg_model, "segmenter TorchScript (+ .json card)");
  app.add_option("--depth-model", o.depth_model, "depth TorchScript (+ .json card)");
  app.add_option("--frames", o.frames, "phantom frames rendered");
  app.add_option("--repeat", o.repeat, "passes over the frames (0: only render and --dump)");
  app.add_option("--step-mm", o.step_mm, "sideways camera travel from frame to frame [mm]");
  app.add_option("--keep-memory", o.keep_memory, "keep_inference_memory() first (1) or not (0)");
  app.add_option("--dump", o.dump, "write the frames here as raw RGB (for the Python side)");
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(
      argc, argv,
      {"bench_perception", "Per-frame time of deploy's perception step and its networks"},
      add_options, run);
}
