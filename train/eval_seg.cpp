// eval_seg: Table I of the paper (IoU, Dice, Recall, Precision as mean +- std over images, and
// ITPA) for a TorchScript segmenter on one or more EndoVis-style sets.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/data/segmentation_folder.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/perception/seg_metrics.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;
namespace ld = lapfov::data;
using nlohmann::json;

namespace {

constexpr char kAbout[] =
    R"(Evaluate a tool-tip segmenter (TorchScript + model card) on EndoVis-style sets: IoU, Dice,
Recall, Precision (mean ± std over images) and ITPA (share of images whose predicted tip
point, the centroid of the largest connected component, lies inside the GT tip region:
the GT tip mask filled to its convex hull; the strict on-mask share is reported too).
Writes OUT/metrics.json, OUT/metrics.md, OUT/per_image.csv, OUT/overlays/*.png.)";

struct Options {
  std::string model_path, out_dir, device = "cpu", tip_mode = "largest";
  std::vector<std::string> data_dirs, names;
  int holdout_last = 0, overlays = 3, threads = 0;
  bool exported_graph = false;
};

void add_options(CLI::App& app, Options& o) {
  // --model: the former name of --seg-model (deploy's and build_heatmap's).
  app.add_option("--seg-model,--model", o.model_path,
                 "TorchScript segmenter with <model>.json card")
      ->required();
  app.add_option("--data", o.data_dirs, "one or more segmentation sets (images/ + masks/)")
      ->required();
  app.add_option("--name", o.names, "row names for the sets (default: folder names)");
  app.add_option("--out", o.out_dir, "output folder")->required();
  app.add_option("--holdout-last", o.holdout_last,
                 "evaluate only the last N ids (sorted) of each set: the frames train_seg "
                 "--holdout-last N held out")
      ->check(CLI::NonNegativeNumber);
  lapfov::app::add_compute_options(app, o.threads, &o.device);
  lapfov::app::add_exported_graph_flag(app, o.exported_graph);
  app.add_option("--tip-mode", o.tip_mode,
                 "tip point for ITPA: largest (centroid of the largest connected component, "
                 "SPEC) | whole (centroid of the mask) | snapped (largest, moved onto the mask)")
      ->check(CLI::IsMember({"largest", "whole", "snapped"}));
  app.add_option("--overlays", o.overlays, "best and worst images (by IoU) to render per set")
      ->check(CLI::NonNegativeNumber);
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--seg-model", "--data"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

json mean_std_json(const lp::MeanStd& m) {
  return {{"mean", m.mean}, {"std", m.std}};
}

std::string pct(const lp::MeanStd& m) {
  char b[64];
  std::snprintf(b, sizeof b, "%.1f ± %.1f", 100 * m.mean, 100 * m.std);
  return b;
}

struct Set {
  std::string name, dir;
  std::vector<ld::SegmentationSample> samples;
};

// All inputs are checked before any work: a bad file fails fast.
std::vector<Set> load_sets(const Options& o) {
  if (!o.names.empty() && o.names.size() != o.data_dirs.size())
    throw std::invalid_argument("--name must be given once per --data");
  std::vector<Set> sets;
  for (size_t i = 0; i < o.data_dirs.size(); ++i) {
    Set s;
    s.dir = o.data_dirs[i];
    s.name = o.names.empty() ? fs::path(o.data_dirs[i]).lexically_normal().filename().string()
                             : o.names[i];
    if (s.name.empty()) s.name = o.data_dirs[i];
    s.samples = ld::SegmentationFolder(o.data_dirs[i]).load_all();
    if (o.holdout_last > 0) {
      if (static_cast<int>(s.samples.size()) < o.holdout_last)
        throw std::invalid_argument(o.data_dirs[i] + ": fewer than --holdout-last images");
      s.samples.erase(s.samples.begin(), s.samples.end() - o.holdout_last);
    }
    sets.push_back(std::move(s));
  }
  return sets;
}

lp::TipMode parse_tip_mode(const std::string& s) {
  return s == "whole"     ? lp::TipMode::kWholeMask
         : s == "snapped" ? lp::TipMode::kSnapToMask
                          : lp::TipMode::kLargestComponent;
}

// Diagnostic beside ITPA: the strict on-mask hit under the snapped rule.
bool hit_snapped_on_mask(const cv::Mat& pred, const cv::Mat& gt) {
  const auto t = lp::tip_point(pred, lp::TipMode::kSnapToMask);
  if (cv::countNonZero(gt) == 0) return !t.has_value();
  return t.has_value() && lp::tip_inside(t->px, gt);
}

// One set's per-image metrics and predictions. The ceilings score the ground-truth mask's own
// tip point like a prediction (what a perfect segmentation reaches), for the region rule and
// the strict rule.
struct SetResult {
  std::vector<lp::SegImageMetrics> per;
  std::vector<cv::Mat> preds;
  int hits_snapped = 0, hits_ceiling = 0, hits_ceiling_on_mask = 0;
  double rate(int hits) const { return per.empty() ? 0.0 : double(hits) / per.size(); }
};

class Evaluator {
 public:
  Evaluator(const lp::SegmentationModel& seg, lp::TipMode mode, const fs::path& out, size_t total)
      : seg_(seg),
        mode_(mode),
        csv_((out / "per_image.csv").string(),
             {"set", "id", "iou", "dice", "recall", "precision", "tip_hit", "tip_hit_on_mask",
              "tip_hit_snapped_on_mask", "gt_ceiling", "gt_ceiling_on_mask", "tip_x_px", "tip_y_px",
              "gt_px", "pred_px"}),
        prog_(static_cast<std::int64_t>(total), "eval_seg", "images", std::cerr) {}

  double inference_s() const { return infer_s_; }
  void finish() { prog_.finish(); }

  SetResult evaluate(const Set& s) {
    SetResult r;
    for (const auto& smp : s.samples) {
      const auto t0 = std::chrono::steady_clock::now();
      cv::Mat pred = seg_.predict_mask(smp.image);
      infer_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const lp::SegImageMetrics m = lp::seg_image_metrics(pred, smp.mask, mode_);
      const bool hit_snapped = hit_snapped_on_mask(pred, smp.mask);
      const lp::SegImageMetrics self = lp::seg_image_metrics(smp.mask, smp.mask, mode_);
      r.hits_snapped += hit_snapped;
      r.hits_ceiling += self.tip_hit;
      r.hits_ceiling_on_mask += self.tip_hit_on_mask;
      csv_.row_text(
          {s.name, smp.id, std::to_string(m.iou), std::to_string(m.dice), std::to_string(m.recall),
           std::to_string(m.precision), m.tip_hit ? "1" : "0", m.tip_hit_on_mask ? "1" : "0",
           hit_snapped ? "1" : "0", self.tip_hit ? "1" : "0", self.tip_hit_on_mask ? "1" : "0",
           m.tip ? std::to_string(m.tip->px.x) : "", m.tip ? std::to_string(m.tip->px.y) : "",
           std::to_string(m.tp + m.fn), std::to_string(m.tp + m.fp)});
      r.per.push_back(m);
      r.preds.push_back(pred);
      prog_.advance();
    }
    return r;
  }

 private:
  const lp::SegmentationModel& seg_;
  lp::TipMode mode_;
  lapfov::app::CsvWriter csv_;
  lapfov::core::Progress prog_;
  double infer_s_ = 0;
};

json set_json(const Set& s, const SetResult& r, const lp::SegSummary& sum) {
  return {{"name", s.name},
          {"dir", s.dir},
          {"num_images", sum.num_images},
          {"iou", mean_std_json(sum.iou)},
          {"dice", mean_std_json(sum.dice)},
          {"recall", mean_std_json(sum.recall)},
          {"precision", mean_std_json(sum.precision)},
          {"itpa", sum.itpa},
          {"itpa_gt_ceiling", r.rate(r.hits_ceiling)},
          {"itpa_on_mask", sum.itpa_on_mask},
          {"itpa_on_mask_gt_ceiling", r.rate(r.hits_ceiling_on_mask)},
          {"itpa_snapped_on_mask", r.rate(r.hits_snapped)}};
}

std::string set_markdown_row(const Set& s, const SetResult& r, const lp::SegSummary& sum) {
  char itpa[128];
  std::snprintf(itpa, sizeof itpa, "%.1f | %.1f | %.1f | %.1f", 100 * sum.itpa,
                100 * r.rate(r.hits_ceiling), 100 * sum.itpa_on_mask,
                100 * r.rate(r.hits_ceiling_on_mask));
  return "| " + s.name + " | " + std::to_string(sum.num_images) + " | " + pct(sum.iou) + " | " +
         pct(sum.dice) + " | " + pct(sum.recall) + " | " + pct(sum.precision) + " | " + itpa +
         " |\n";
}

// Best and worst cases by IoU.
void write_overlays(const fs::path& out, const Set& s, const SetResult& r, int overlays) {
  std::vector<size_t> order(r.per.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return r.per[a].iou > r.per[b].iou; });
  const size_t k = std::min<size_t>(overlays, order.size());
  auto render = [&](size_t idx, const std::string& tag) {
    cv::Mat ov =
        lp::seg_overlay(s.samples[idx].image, r.preds[idx], s.samples[idx].mask, r.per[idx]);
    cv::cvtColor(ov, ov, cv::COLOR_RGB2BGR);
    const fs::path p = out / "overlays" / (s.name + "_" + tag + "_" + s.samples[idx].id + ".png");
    if (!cv::imwrite(p.string(), ov)) throw std::runtime_error(p.string() + ": cannot write");
  };
  for (size_t i = 0; i < k; ++i) render(order[i], "best" + std::to_string(i + 1));
  for (size_t i = 0; i < k; ++i)
    render(order[order.size() - 1 - i], "worst" + std::to_string(i + 1));
}

std::string markdown_footer(const Options& o, const lp::SegmentationModel& seg) {
  return "\nUnit: percent (mean ± std over images). Model: `" + o.model_path + "` (sha256 " +
         seg.card().sha256.substr(0, 12) + "…), input " + std::to_string(seg.card().input_width) +
         "x" + std::to_string(seg.card().input_height) + ", tip point: " + o.tip_mode +
         ". ITPA: the tip point lies in the GT tip region (the GT tip mask filled to its convex "
         "hull: the metal and the space between open jaws); ITPA on mask: the strict reading, "
         "on a GT tip pixel; ceiling: the same score for the GT mask's own tip point (what a "
         "perfect segmentation reaches).\n";
}

int run(const Options& o) {
  const std::vector<Set> sets = load_sets(o);
  if (o.threads > 0) lp::set_inference_threads(o.threads);
  const lp::SegmentationModel seg =
      lp::SegmentationModel::load(o.model_path, o.device, lp::graph_mode(o.exported_graph));
  const fs::path out(o.out_dir);
  fs::create_directories(out / "overlays");
  size_t total = 0;
  for (const auto& s : sets) total += s.samples.size();
  Evaluator ev(seg, parse_tip_mode(o.tip_mode), out, total);
  json j = {{"model", o.model_path},
            {"model_sha256", seg.card().sha256},
            {"input_size", {seg.card().input_height, seg.card().input_width}},
            {"tip_mode", o.tip_mode},
            {"graph", lp::graph_name(lp::graph_mode(o.exported_graph))},
            {"sets", json::array()}};
  std::string md =
      "| Set | n | IoU | Dice | Recall | Precision | ITPA | ITPA ceiling | ITPA on mask "
      "| on-mask ceiling |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : sets) {
    const SetResult r = ev.evaluate(s);
    const lp::SegSummary sum = lp::summarize(r.per);
    j["sets"].push_back(set_json(s, r, sum));
    md += set_markdown_row(s, r, sum);
    write_overlays(out, s, r, o.overlays);
  }
  ev.finish();
  j["inference_ms_per_image"] = total ? 1000.0 * ev.inference_s() / total : 0.0;
  md += markdown_footer(o, seg);
  std::ofstream(out / "metrics.json") << j.dump(2) << "\n";
  std::ofstream(out / "metrics.md") << md;
  std::cout << md;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"eval_seg", kAbout}, add_options, run);
}
