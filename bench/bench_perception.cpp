// The whole perception step of `deploy` (tip mask -> tracked tip -> depth at the tip) and its two
// networks, per frame, over rendered phantom frames, one LibTorch intra-op thread: the graphs as
// exported against the graphs deploy serves (frozen, optimize_for_inference), and the step with
// the depth network after the segmenter against beside it. Variants alternate frame by frame, so
// they share the machine's noise. bench/bench_perception.sh runs it with and without
// keep_inference_memory and next to the same weights in PyTorch eager (Python), in one run.
//
//   bench_perception [--frames 60] [--repeat 3] [--glibc-defaults] [--dump frames.rgb]
//   bench_perception --frames 300 --repeat 0 --step-mm 0.05 --dump frames.rgb   (frames only)
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "lapfov/app/tool_main.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/inference.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/runtime/run_log.hpp"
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
  bool glibc_defaults = false;
  std::string dump;
};

int run(const Options& o) {
  if (o.frames < 1 || o.repeat < 0)
    throw std::invalid_argument("--frames must be >= 1 and --repeat >= 0");
  lp::set_inference_threads(1);
  const bool kept = !o.glibc_defaults && lp::keep_inference_memory();
  const lapfov::test::PhantomFrames p =
      lapfov::test::sliding_phantom_frames(o.frames, 15.0, 1e-3 * o.step_mm);
  if (!o.dump.empty()) {  // raw RGB, frame after frame, for bench_perception_eager.py
    std::ofstream out(o.dump, std::ios::binary);
    for (const auto& f : p.frames)
      out.write(reinterpret_cast<const char*>(f.rgb.data),
                static_cast<std::streamsize>(f.rgb.total() * 3));
    if (!out) throw std::runtime_error("--dump " + o.dump + ": cannot write");
  }
  const cv::Size size(p.cam.width, p.cam.height);
  std::printf("{\"frames\": %d, \"width\": %d, \"height\": %d", o.frames, size.width, size.height);
  if (o.repeat == 0) {
    std::printf("}\n");
    return 0;
  }
  const auto seg_a = lp::SegmentationModel::load(o.seg_model, "cpu", GraphMode::kAsExported);
  const auto seg_o = lp::SegmentationModel::load(o.seg_model, "cpu", GraphMode::kOptimized);
  const lp::DepthPredictor depth_a(o.depth_model, "cpu", GraphMode::kAsExported);
  const lp::DepthPredictor depth_o(o.depth_model, "cpu", GraphMode::kOptimized);
  lapfov::runtime::TipStepOptions so = lapfov::runtime::TipStepOptions::online(40.0, size);
  lapfov::runtime::TipStep step_beside(so, &seg_o, &depth_o);  // what deploy runs
  so.concurrent_depth = false;
  lapfov::runtime::TipStep step_after(so, &seg_o, &depth_o);     // the same, one after the other
  lapfov::runtime::TipStep step_exported(so, &seg_a, &depth_a);  // the exported graphs, likewise
  struct Variant {
    Variant(const char* n, std::function<bool(const lapfov::data::SourceFrame&)> r,
            lapfov::runtime::TipStep* s = nullptr)
        : name(n), run(std::move(r)), step(s) {}
    const char* name;
    std::function<bool(const lapfov::data::SourceFrame&)> run;  // true: a tip was found
    lapfov::runtime::TipStep* step;                             // reset before every pass
    std::vector<double> ms;
    int found = 0;
  };
  std::vector<Variant> variants{
      {"segmenter, as exported", [&](const auto& f) { return !seg_a.predict_mask(f.rgb).empty(); }},
      {"segmenter, optimized", [&](const auto& f) { return !seg_o.predict_mask(f.rgb).empty(); }},
      {"depth, as exported", [&](const auto& f) { return !depth_a.predict(f.rgb).empty(); }},
      {"depth, optimized", [&](const auto& f) { return !depth_o.predict(f.rgb).empty(); }},
      {"step, as exported, depth after the segmenter",
       [&](const auto& f) { return step_exported.process(f).found; }, &step_exported},
      {"step, optimized, depth after the segmenter",
       [&](const auto& f) { return step_after.process(f).found; }, &step_after},
      {"step, optimized, depth beside the segmenter",
       [&](const auto& f) { return step_beside.process(f).found; }, &step_beside},
  };
  for (int r = -1; r < o.repeat; ++r) {  // pass -1: warm-up, not timed
    for (Variant& v : variants)
      if (v.step) v.step->reset();  // the view jumps back to the first frame
    for (const auto& f : p.frames)
      for (Variant& v : variants) {
        const auto t0 = std::chrono::steady_clock::now();
        const bool found = v.run(f);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        if (r < 0) continue;
        v.ms.push_back(ms);
        v.found += found;
      }
  }
  std::printf(", \"keep_inference_memory\": %s, \"repeat\": %d, \"variants\": {",
              kept ? "true" : "false", o.repeat);
  const char* sep = "";
  for (const Variant& v : variants) {
    std::printf("%s\"%s\": {\"p50_ms\": %.3f, \"p95_ms\": %.3f", sep, v.name,
                lapfov::runtime::percentile(v.ms, 0.5), lapfov::runtime::percentile(v.ms, 0.95));
    if (v.step) std::printf(", \"tips_found\": %d", v.found);
    std::printf("}");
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
  app.add_flag("--glibc-defaults", o.glibc_defaults,
               "leave glibc malloc as it is (no keep_inference_memory())");
  app.add_option("--dump", o.dump, "write the frames here as raw RGB (for the Python side)");
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(
      argc, argv,
      {"bench_perception", "Per-frame time of deploy's perception step and its networks"},
      add_options, run);
}
