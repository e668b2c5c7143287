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
#include "lapfov/core/progress.hpp"
#include "lapfov/data/segmentation_folder.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/perception/seg_metrics.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;
namespace ld = lapfov::data;
using nlohmann::json;

namespace {

json mean_std_json(const lp::MeanStd& m) {
  return {{"mean", m.mean}, {"std", m.std}};
}

std::string pct(const lp::MeanStd& m) {
  char b[64];
  std::snprintf(b, sizeof b, "%.1f ± %.1f", 100 * m.mean, 100 * m.std);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Evaluate a tool-tip segmenter (TorchScript + model card) on EndoVis-style sets: IoU, Dice,\n"
      "Recall, Precision (mean ± std over images) and ITPA (share of images whose predicted tip\n"
      "point, the centroid of the largest connected component, lies inside the GT tip region:\n"
      "the GT tip mask filled to its convex hull; the strict on-mask share is reported too).\n"
      "Writes OUT/metrics.json, OUT/metrics.md, OUT/per_image.csv, OUT/overlays/*.png.",
      "eval_seg"};
  lapfov::app::add_config_option(app);
  std::string model_path, out_dir, device = "cpu", tip_mode = "largest";
  std::vector<std::string> data_dirs, names;
  int holdout_last = 0, overlays = 3, threads = 0;
  app.add_option("--model", model_path, "TorchScript segmenter with <model>.json card")->required();
  app.add_option("--data", data_dirs, "one or more segmentation sets (images/ + masks/)")
      ->required();
  app.add_option("--name", names, "row names for the sets (default: folder names)");
  app.add_option("--out", out_dir, "output folder")->required();
  app.add_option("--holdout-last", holdout_last,
                 "evaluate only the last N ids (sorted) of each set: the frames train_seg "
                 "--holdout-last N held out")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--device", device, "cpu | cuda[:N]")->capture_default_str();
  app.add_option("--threads", threads, "LibTorch intra-op threads (0 = LibTorch default)")
      ->capture_default_str();
  app.add_option("--tip-mode", tip_mode,
                 "tip point for ITPA: largest (centroid of the largest connected component, "
                 "SPEC) | whole (centroid of the mask) | snapped (largest, moved onto the mask)")
      ->check(CLI::IsMember({"largest", "whole", "snapped"}))
      ->capture_default_str();
  app.add_option("--overlays", overlays, "best and worst images (by IoU) to render per set")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();

  return lapfov::app::run_main(app, argc, argv, [&] {
    if (!names.empty() && names.size() != data_dirs.size())
      throw std::invalid_argument("--name must be given once per --data");
    // All inputs are checked before any work: a bad file fails fast.
    struct Set {
      std::string name, dir;
      std::vector<ld::SegmentationSample> samples;
    };
    std::vector<Set> sets;
    for (size_t i = 0; i < data_dirs.size(); ++i) {
      Set s;
      s.dir = data_dirs[i];
      s.name =
          names.empty() ? fs::path(data_dirs[i]).lexically_normal().filename().string() : names[i];
      if (s.name.empty()) s.name = data_dirs[i];
      s.samples = ld::SegmentationFolder(data_dirs[i]).load_all();
      if (holdout_last > 0) {
        if (static_cast<int>(s.samples.size()) < holdout_last)
          throw std::invalid_argument(data_dirs[i] + ": fewer than --holdout-last images");
        s.samples.erase(s.samples.begin(), s.samples.end() - holdout_last);
      }
      sets.push_back(std::move(s));
    }
    if (threads > 0) lp::set_inference_threads(threads);
    const lp::SegmentationModel seg = lp::SegmentationModel::load(model_path, device);
    const lp::TipMode mode = tip_mode == "whole"     ? lp::TipMode::kWholeMask
                             : tip_mode == "snapped" ? lp::TipMode::kSnapToMask
                                                     : lp::TipMode::kLargestComponent;
    // Diagnostics beside ITPA: the strict on-mask hit under the snapped rule, and the ceilings
    // (the ground-truth mask's own tip point scored like a prediction: what a perfect
    // segmentation reaches) for the region rule and the strict rule.
    auto gt_self = [mode](const cv::Mat& gt) { return lp::seg_image_metrics(gt, gt, mode); };
    auto hit_snapped_on_mask = [](const cv::Mat& pred, const cv::Mat& gt) {
      const auto t = lp::tip_point(pred, lp::TipMode::kSnapToMask);
      if (cv::countNonZero(gt) == 0) return !t.has_value();
      return t.has_value() && lp::tip_inside(t->px, gt);
    };
    const fs::path out(out_dir);
    fs::create_directories(out / "overlays");
    lapfov::app::CsvWriter csv((out / "per_image.csv").string(),
                               {"set", "id", "iou", "dice", "recall", "precision", "tip_hit",
                                "tip_hit_on_mask", "tip_hit_snapped_on_mask", "gt_ceiling",
                                "gt_ceiling_on_mask", "tip_x_px", "tip_y_px", "gt_px", "pred_px"});
    json j = {{"model", model_path},
              {"model_sha256", seg.card().sha256},
              {"input_size", {seg.card().input_height, seg.card().input_width}},
              {"tip_mode", tip_mode},
              {"sets", json::array()}};
    std::string md =
        "| Set | n | IoU | Dice | Recall | Precision | ITPA | ITPA ceiling | ITPA on mask "
        "| on-mask ceiling |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n";
    size_t total = 0;
    for (const auto& s : sets) total += s.samples.size();
    lapfov::core::Progress prog(static_cast<std::int64_t>(total), "eval_seg", "images", std::cerr);
    double infer_s = 0;
    for (const auto& s : sets) {
      std::vector<lp::SegImageMetrics> per;
      std::vector<cv::Mat> preds;
      int hits_snapped = 0, hits_ceiling = 0, hits_ceiling_on_mask = 0;
      for (const auto& smp : s.samples) {
        const auto t0 = std::chrono::steady_clock::now();
        cv::Mat pred = seg.predict_mask(smp.image);
        infer_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const lp::SegImageMetrics m = lp::seg_image_metrics(pred, smp.mask, mode);
        const bool hit_snapped = hit_snapped_on_mask(pred, smp.mask);
        const lp::SegImageMetrics self = gt_self(smp.mask);
        hits_snapped += hit_snapped;
        hits_ceiling += self.tip_hit;
        hits_ceiling_on_mask += self.tip_hit_on_mask;
        csv.row_text({s.name, smp.id, std::to_string(m.iou), std::to_string(m.dice),
                      std::to_string(m.recall), std::to_string(m.precision), m.tip_hit ? "1" : "0",
                      m.tip_hit_on_mask ? "1" : "0", hit_snapped ? "1" : "0",
                      self.tip_hit ? "1" : "0", self.tip_hit_on_mask ? "1" : "0",
                      m.tip ? std::to_string(m.tip->px.x) : "",
                      m.tip ? std::to_string(m.tip->px.y) : "", std::to_string(m.tp + m.fn),
                      std::to_string(m.tp + m.fp)});
        per.push_back(m);
        preds.push_back(pred);
        prog.advance();
      }
      const lp::SegSummary sum = lp::summarize(per);
      auto rate = [&per](int hits) { return per.empty() ? 0.0 : double(hits) / per.size(); };
      j["sets"].push_back({{"name", s.name},
                           {"dir", s.dir},
                           {"num_images", sum.num_images},
                           {"iou", mean_std_json(sum.iou)},
                           {"dice", mean_std_json(sum.dice)},
                           {"recall", mean_std_json(sum.recall)},
                           {"precision", mean_std_json(sum.precision)},
                           {"itpa", sum.itpa},
                           {"itpa_gt_ceiling", rate(hits_ceiling)},
                           {"itpa_on_mask", sum.itpa_on_mask},
                           {"itpa_on_mask_gt_ceiling", rate(hits_ceiling_on_mask)},
                           {"itpa_snapped_on_mask", rate(hits_snapped)}});
      char itpa[128];
      std::snprintf(itpa, sizeof itpa, "%.1f | %.1f | %.1f | %.1f", 100 * sum.itpa,
                    100 * rate(hits_ceiling), 100 * sum.itpa_on_mask,
                    100 * rate(hits_ceiling_on_mask));
      md += "| " + s.name + " | " + std::to_string(sum.num_images) + " | " + pct(sum.iou) + " | " +
            pct(sum.dice) + " | " + pct(sum.recall) + " | " + pct(sum.precision) + " | " + itpa +
            " |\n";
      // Best and worst cases by IoU.
      std::vector<size_t> order(per.size());
      for (size_t i = 0; i < order.size(); ++i) order[i] = i;
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t a, size_t b) { return per[a].iou > per[b].iou; });
      const size_t k = std::min<size_t>(overlays, order.size());
      auto render = [&](size_t idx, const std::string& tag) {
        cv::Mat ov =
            lp::seg_overlay(s.samples[idx].image, preds[idx], s.samples[idx].mask, per[idx]);
        cv::cvtColor(ov, ov, cv::COLOR_RGB2BGR);
        const fs::path p =
            out / "overlays" / (s.name + "_" + tag + "_" + s.samples[idx].id + ".png");
        if (!cv::imwrite(p.string(), ov)) throw std::runtime_error(p.string() + ": cannot write");
      };
      for (size_t i = 0; i < k; ++i) render(order[i], "best" + std::to_string(i + 1));
      for (size_t i = 0; i < k; ++i)
        render(order[order.size() - 1 - i], "worst" + std::to_string(i + 1));
    }
    prog.finish();
    j["inference_ms_per_image"] = total ? 1000.0 * infer_s / total : 0.0;
    md += "\nUnit: percent (mean ± std over images). Model: `" + model_path + "` (sha256 " +
          seg.card().sha256.substr(0, 12) + "…), input " + std::to_string(seg.card().input_width) +
          "x" + std::to_string(seg.card().input_height) + ", tip point: " + tip_mode +
          ". ITPA: the tip point lies in the GT tip region (the GT tip mask filled to its convex "
          "hull: the metal and the space between open jaws); ITPA on mask: the strict reading, "
          "on a GT tip pixel; ceiling: the same score for the GT mask's own tip point (what a "
          "perfect segmentation reaches).\n";
    std::ofstream(out / "metrics.json") << j.dump(2) << "\n";
    std::ofstream(out / "metrics.md") << md;
    std::cout << md;
    return 0;
  });
}
