// eval_depth: Table II of the paper on pose-logged sequences with GT depth and tip masks. The tip
// depth is the median depth inside the tip mask, for RoboDepth (network) and for the classical
// cylinder baseline (Doignon et al. 2007), on the same frames.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/cylinder.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/motion_scale.hpp"
#include "lapfov/perception/seg_infer.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;
namespace ld = lapfov::data;

namespace {

constexpr char kAbout[] =
    R"(Evaluate tool-tip depth as in the paper's Table II: AbsRel and RMSE per GT tip-depth bin
[0.04,0.08), [0.08,0.12), [0.12,0.16] m and overall (mean ± std over frames), dense
AbsRel/RMSE/delta<1.25 (inside the scope's image circle), and time per frame, for RoboDepth (--depth-model) and the cylinder
baseline on the same frames. Tip depth = median of the depth map inside the tip mask
(ground-truth tip masks, or --tip-seg-model's; the cylinder fits the GT tool mask's
edges, or --tool-seg-model's). Writes OUT/depth_eval.json, OUT/table2.md,
OUT/per_frame.csv and OUT/qualitative.png.)";

struct Options {
  std::vector<std::string> data;
  std::string model, out, method = "both", device = "cpu", tip_seg_model, tool_seg_model;
  double baseline_scale = 1.0;
  bool exported_graph = false;
  int every = 1, max_frames = 0, threads = 1, num_qualitative = 4, ms_gap = 0, ms_window = 15,
      ms_radius = 0;
  lp::MotionScaleOptions ms;
  lp::CylinderOptions cyl;
  std::vector<double> edges = lp::default_depth_bin_edges();

  bool use_net() const { return method != "cylinder"; }
  bool use_cyl() const { return method != "net"; }
  bool use_ms() const { return use_net() && ms_gap > 0; }
};

void add_motion_scale_options(CLI::App& app, Options& o) {
  app.add_option("--motion-scale-gap", o.ms_gap,
                 "also report 'RoboDepth + motion scale' (beyond the paper): the network's depth "
                 "times a scale estimated online from frame i-GAP warped into frame i with the "
                 "logged poses (running median per sequence, causal); 0 = off")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--motion-scale-window", o.ms_window,
                 "estimates in the running median of the motion scale")
      ->check(CLI::PositiveNumber);
  app.add_option("--motion-scale-roi", o.ms_radius,
                 "score the motion scale only on the tissue within this radius of the tip mask "
                 "[px at the file's resolution], the instrument excluded; 0 = whole image")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--motion-scale-steps", o.ms.steps, "log-spaced scale candidates in [0.5, 2]");
  app.add_option("--motion-scale-min-baseline", o.ms.min_baseline_m,
                 "camera translations shorter than this give no motion-scale estimate [m]");
}

void add_options(CLI::App& app, Options& o) {
  // --model, --bins: the former names of --depth-model (deploy's) and --depth-bins.
  app.add_option("--depth-model,--model", o.model, "RoboDepth TorchScript model (card beside it)");
  app.add_option("--data", o.data, "sequence file(s) with depth + tip_mask + tool_mask")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--method", o.method, "net | cylinder | both")
      ->check(CLI::IsMember({"net", "cylinder", "both"}));
  app.add_option("--every", o.every, "use every k-th frame")->check(CLI::PositiveNumber);
  app.add_option("--max-frames", o.max_frames, "stop after this many frames (0 = all)");
  app.add_option("--shaft-radius", o.cyl.shaft_radius_m,
                 "instrument shaft radius for the cylinder baseline [m]");
  app.add_option("--baseline-scale", o.baseline_scale,
                 "run the cylinder baseline on masks resized by this factor (0.5 = the CPU model's "
                 "160x128)")
      ->check(CLI::Range(0.1, 1.0));
  app.add_option("--tip-seg-model", o.tip_seg_model,
                 "tip segmenter (TorchScript + card): its predicted tip mask selects the pixels of "
                 "both methods instead of the GT tip mask (the GT mask still gives the GT depth)");
  app.add_option("--tool-seg-model", o.tool_seg_model,
                 "whole-instrument segmenter: the cylinder fits its predicted mask's edges instead "
                 "of the GT tool mask's");
  app.add_option("--depth-bins,--bins", o.edges, "tip-depth bin edges [m]");
  lapfov::app::add_compute_options(app, o.threads, &o.device);
  lapfov::app::add_exported_graph_flag(app, o.exported_graph);
  app.add_option("--qualitative", o.num_qualitative, "frames in qualitative.png");
  add_motion_scale_options(app, o);
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead,
                          {"--depth-model", "--data", "--tip-seg-model", "--tool-seg-model"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

cv::Mat colour_depth(const cv::Mat& depth_m, double lo, double hi) {
  cv::Mat u8;
  depth_m.convertTo(u8, CV_8U, 255.0 / (hi - lo), -255.0 * lo / (hi - lo));
  cv::Mat c;
  cv::applyColorMap(u8, c, cv::COLORMAP_TURBO);
  return c;
}

struct Item {
  int file;
  std::string seq;
  int frame;
};

// The opened sequence files and the frames to evaluate, every input checked before any work.
struct Inputs {
  std::vector<ld::SequenceFile> files;
  std::vector<Item> items;
};

Inputs collect_frames(const Options& o) {
  Inputs in;
  for (size_t f = 0; f < o.data.size(); ++f) {
    in.files.emplace_back(o.data[f]);
    for (const auto& name : in.files.back().names()) {
      const auto& m = in.files.back().meta(name);
      if (!m.has_depth || !m.has_tip_mask || (o.use_cyl() && !m.has_tool_mask))
        throw std::invalid_argument(o.data[f] + ": /sequences/" + name + ": needs depth, tip_mask" +
                                    (o.use_cyl() ? " and tool_mask" : "") + " for evaluation");
      for (int i = 0; i < m.num_frames; i += o.every)
        in.items.push_back({static_cast<int>(f), name, i});
    }
  }
  if (o.max_frames > 0 && static_cast<int>(in.items.size()) > o.max_frames) {
    std::vector<Item> sub;  // spread evenly over all sequences
    for (int k = 0; k < o.max_frames; ++k)
      sub.push_back(in.items[k * in.items.size() / o.max_frames]);
    in.items = sub;
  }
  return in;
}

struct Models {
  std::unique_ptr<lp::DepthPredictor> net;
  std::optional<lp::SegmentationModel> tip_seg, tool_seg;
};

Models load_models(const Options& o) {
  Models m;
  if (o.use_net()) {
    if (o.threads > 0) lp::set_inference_threads(o.threads);
    m.net =
        std::make_unique<lp::DepthPredictor>(o.model, o.device, lp::graph_mode(o.exported_graph));
  }
  if (!o.tip_seg_model.empty())
    m.tip_seg.emplace(
        lp::SegmentationModel::load(o.tip_seg_model, o.device, lp::graph_mode(o.exported_graph)));
  if (!o.tool_seg_model.empty())
    m.tool_seg.emplace(
        lp::SegmentationModel::load(o.tool_seg_model, o.device, lp::graph_mode(o.exported_graph)));
  return m;
}

// One method's tip-depth samples and time over the evaluated frames.
struct Tally {
  lp::DepthMethodResult result;
  std::vector<lp::TipDepthSample> samples;
  double seconds = 0;

  void add(bool ok, double gt, double estimate) {
    if (ok)
      samples.push_back({gt, estimate});
    else
      ++result.failures;
  }
  lp::DepthMethodResult finish(const std::vector<double>& edges) const {
    lp::DepthMethodResult r = result;
    r.tip = lp::tip_depth_report(samples, edges);
    r.time_per_frame_s = r.frames ? seconds / r.frames : 0.0;
    return r;
  }
};

// Everything the frame loop accumulates.
struct Evaluation {
  Tally net, cyl, net_ms;
  lp::DenseDepthAccumulator dense{0.01, 1.0};
  std::map<std::string, lp::MotionScaleTracker> trackers;  // per file/sequence
  std::map<std::string, cv::Mat> fov_cache;                // per file/sequence
  int ms_accepted = 0, ms_tried = 0, skipped_no_tip = 0;
  std::vector<cv::Mat> qual;

  Evaluation() {
    net.result.method = "RoboDepth";
    net_ms.result.method = "RoboDepth + motion scale (ours, beyond the paper)";
    cyl.result.method = "Cylinder (Doignon 2007)";
  }
};

// One frame: its data, the masks the methods work from and their estimates.
struct FrameCase {
  FrameCase(const Item& it, const ld::SequenceFile& file)
      : item(it),
        meta(file.meta(it.seq)),
        frame(file.read_frame(it.seq, it.frame)),
        gt(lp::median_in_mask(frame.depth, frame.tip_mask)) {}
  const Item& item;
  const ld::SequenceMeta& meta;
  ld::Frame frame;
  double gt;  // GT tip depth [m]: NaN when the tip is out of view
  cv::Mat tip_mask, tool_mask;
};

struct Estimates {
  double net = NAN, cyl = NAN, net_ms = NAN, net_s = 0, cyl_s = 0, scale = NAN;
  cv::Mat depth;  // the network's depth map (empty without it)
  lp::CylinderFit fit;
};

// The scope's image circle of a sequence, from three of its frames (cached per sequence).
const cv::Mat& fov_mask(Evaluation& ev, const Inputs& in, const FrameCase& fc) {
  const std::string key = std::to_string(fc.item.file) + "/" + fc.item.seq;
  auto fov = ev.fov_cache.find(key);
  if (fov == ev.fov_cache.end()) {
    std::vector<cv::Mat> frames;
    for (int i : {0, fc.meta.num_frames / 2, fc.meta.num_frames - 1})
      frames.push_back(
          in.files[fc.item.file].read_frame(fc.item.seq, i, ld::FrameFields::image_only()).image);
    fov =
        ev.fov_cache.emplace(key, lp::scope_fov_mask(frames, fc.meta.width, fc.meta.height)).first;
  }
  return fov->second;
}

// Online and causal: frame i-gap and frame i, their logged poses, this frame's depth.
void run_motion_scale(const Options& o, const Inputs& in, const FrameCase& fc, const cv::Mat& fov,
                      Evaluation& ev, Estimates& e) {
  const auto t1 = std::chrono::steady_clock::now();
  const Item& it = fc.item;
  const std::string key = std::to_string(it.file) + "/" + it.seq;
  auto& tracker = ev.trackers.try_emplace(key, o.ms_window).first->second;
  if (it.frame >= o.ms_gap) {
    const ld::Frame src =
        in.files[it.file].read_frame(it.seq, it.frame - o.ms_gap, ld::FrameFields::image_only());
    const Eigen::Matrix4d T_m_n = lapfov::core::inverse(src.T_base_ee * fc.meta.T_ee_cam) *
                                  (fc.frame.T_base_ee * fc.meta.T_ee_cam);
    const cv::Mat roi =
        o.ms_radius > 0 ? lp::tip_neighbourhood(fc.tip_mask, fc.tool_mask, o.ms_radius) : cv::Mat();
    const auto est = lp::estimate_motion_scale(e.depth, fc.frame.image, src.image, fc.meta.K, T_m_n,
                                               fov, o.ms, roi);
    ++ev.ms_tried;
    if (est.ok) ++ev.ms_accepted;
    tracker.add(est);
  }
  e.scale = tracker.scale();
  e.net_ms = e.net * e.scale;
  ev.net_ms.seconds += e.net_s + seconds_since(t1);
  ++ev.net_ms.result.frames;
  ev.net_ms.add(std::isfinite(e.net_ms), fc.gt, e.net_ms);
}

void run_net(const Options& o, const Inputs& in, const lp::DepthPredictor& net, const FrameCase& fc,
             Evaluation& ev, Estimates& e) {
  const auto t0 = std::chrono::steady_clock::now();
  e.depth = net.predict(fc.frame.image);
  e.net = lp::median_in_mask(e.depth, fc.tip_mask);
  e.net_s = seconds_since(t0);
  ev.net.seconds += e.net_s;
  ++ev.net.result.frames;
  // Dense metrics inside the scope's image circle only (the black border has GT depth but no
  // image, and is masked out of training).
  const cv::Mat& fov = fov_mask(ev, in, fc);
  ev.dense.add(e.depth, fc.frame.depth, fov);
  ev.net.add(std::isfinite(e.net), fc.gt, e.net);
  if (o.use_ms()) run_motion_scale(o, in, fc, fov, ev, e);
}

lp::CylinderFit fit_cylinder(const Options& o, const FrameCase& fc) {
  const ld::SequenceMeta& meta = fc.meta;
  if (o.baseline_scale == 1.0)
    return lp::estimate_tool_cylinder(fc.tool_mask, fc.tip_mask, meta.K, o.cyl);
  // The baseline at another resolution (e.g. the network's): masks area-resampled and
  // re-thresholded, intrinsics scaled about pixel centres.
  const int w = static_cast<int>(std::lround(meta.width * o.baseline_scale));
  const int h = static_cast<int>(std::lround(meta.height * o.baseline_scale));
  cv::Mat tool, tip;
  cv::resize(fc.tool_mask > 0, tool, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  cv::resize(fc.tip_mask > 0, tip, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  Eigen::Matrix3d Ks = meta.K;
  Ks.row(0) *= static_cast<double>(w) / meta.width;
  Ks.row(1) *= static_cast<double>(h) / meta.height;
  Ks(0, 2) = (meta.K(0, 2) + 0.5) * w / meta.width - 0.5;
  Ks(1, 2) = (meta.K(1, 2) + 0.5) * h / meta.height - 0.5;
  return lp::estimate_tool_cylinder(tool > 127, tip > 127, Ks, o.cyl);
}

void run_cylinder(const Options& o, const FrameCase& fc, Evaluation& ev, Estimates& e) {
  const auto t0 = std::chrono::steady_clock::now();
  e.fit = fit_cylinder(o, fc);
  e.cyl_s = seconds_since(t0);
  ev.cyl.seconds += e.cyl_s;
  ++ev.cyl.result.frames;
  if (e.fit.ok) e.cyl = e.fit.tip_depth_m;
  ev.cyl.add(e.fit.ok, fc.gt, e.cyl);
}

// One row of qualitative.png: image, GT depth, the network's depth, the cylinder's axis.
cv::Mat qualitative_strip(const Options& o, const FrameCase& fc, const Estimates& e) {
  cv::Mat bgr;
  cv::cvtColor(fc.frame.image, bgr, cv::COLOR_RGB2BGR);
  std::vector<cv::Mat> row{bgr, colour_depth(fc.frame.depth, 0.03, 0.2)};
  if (!e.depth.empty()) row.push_back(colour_depth(e.depth, 0.03, 0.2));
  if (o.use_cyl()) {
    cv::Mat c = bgr.clone();
    if (e.fit.ok) {
      // Reproject the estimated axis (the paper's Fig. 5 black line).
      const Eigen::Vector3d a = e.fit.axis_point_cam - 0.1 * e.fit.axis_dir_cam,
                            b = e.fit.axis_point_cam + 0.1 * e.fit.axis_dir_cam;
      auto proj = [&](const Eigen::Vector3d& p) {
        const Eigen::Vector3d q = fc.meta.K * p;
        return cv::Point(static_cast<int>(q.x() / q.z()), static_cast<int>(q.y() / q.z()));
      };
      if (a.z() > 0 && b.z() > 0) cv::line(c, proj(a), proj(b), cv::Scalar(0, 0, 0), 2);
    }
    row.push_back(c);
  }
  std::ostringstream label;
  label << fc.item.seq << "/" << fc.item.frame << " GT " << std::fixed << std::setprecision(1)
        << fc.gt * 1e3 << " mm, net " << e.net * 1e3 << " mm, cyl " << e.cyl * 1e3 << " mm";
  cv::Mat strip;
  cv::hconcat(row, strip);
  cv::putText(strip, label.str(), {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1,
              cv::LINE_AA);
  return strip;
}

void evaluate_frames(const Options& o, const Inputs& in, const Models& models, Evaluation& ev) {
  lapfov::app::CsvWriter csv(o.out + "/per_frame.csv",
                             {"file", "sequence", "frame", "gt_tip_m", "net_tip_m", "cyl_tip_m",
                              "net_s", "cyl_s", "motion_scale", "net_ms_tip_m"});
  const int qual_every =
      std::max<int>(1, static_cast<int>(in.items.size()) / std::max(1, o.num_qualitative));
  lapfov::core::Progress prog(static_cast<int64_t>(in.items.size()), "eval_depth", "frames",
                              std::cout, 5.0);
  for (size_t k = 0; k < in.items.size(); ++k) {
    const Item& it = in.items[k];
    FrameCase fc(it, in.files[it.file]);
    if (!std::isfinite(fc.gt)) {  // tip out of view in this frame
      ++ev.skipped_no_tip;
      prog.advance();
      continue;
    }
    // Masks the methods work from: ground truth, or the segmenters' predictions (their time is
    // not counted in either method's time per frame).
    fc.tip_mask = models.tip_seg ? models.tip_seg->predict_mask(fc.frame.image) : fc.frame.tip_mask;
    fc.tool_mask =
        models.tool_seg ? models.tool_seg->predict_mask(fc.frame.image) : fc.frame.tool_mask;
    Estimates e;
    if (o.use_net()) run_net(o, in, *models.net, fc, ev, e);
    if (o.use_cyl()) run_cylinder(o, fc, ev, e);
    csv.row_text({o.data[it.file], it.seq, std::to_string(it.frame), std::to_string(fc.gt),
                  std::to_string(e.net), std::to_string(e.cyl), std::to_string(e.net_s),
                  std::to_string(e.cyl_s), std::to_string(e.scale), std::to_string(e.net_ms)});
    if (o.num_qualitative > 0 && static_cast<int>(k) % qual_every == 0 &&
        static_cast<int>(ev.qual.size()) < o.num_qualitative)
      ev.qual.push_back(qualitative_strip(o, fc, e));
    prog.advance();
  }
  prog.finish();
}

std::vector<lp::DepthMethodResult> method_results(const Options& o, const Evaluation& ev) {
  std::vector<lp::DepthMethodResult> results;
  if (o.use_net()) {
    results.push_back(ev.net.finish(o.edges));
    results.back().dense = ev.dense.result();
  }
  if (o.use_ms()) {
    results.push_back(ev.net_ms.finish(o.edges));
    // No estimate passed its checks: every frame kept x1, a copy of RoboDepth's row; say so.
    if (ev.ms_accepted == 0)
      results.back().method += " [no scale estimate accepted: x1, the same as RoboDepth]";
  }
  if (o.use_cyl()) results.push_back(ev.cyl.finish(o.edges));
  return results;
}

// The run's settings beside the results in depth_eval.json.
nlohmann::json run_description(const Options& o, const Evaluation& ev, size_t items) {
  nlohmann::json extra;
  extra["data"] = o.data;
  extra["model"] = o.model;
  extra["tip_mask_source"] = o.tip_seg_model.empty() ? "ground truth" : o.tip_seg_model;
  extra["tool_mask_source"] = o.tool_seg_model.empty() ? "ground truth" : o.tool_seg_model;
  extra["every"] = o.every;
  extra["frames_evaluated"] = items - ev.skipped_no_tip;
  extra["frames_without_tip"] = ev.skipped_no_tip;
  extra["torch_threads"] = o.threads;
  extra["graph"] = lp::graph_name(lp::graph_mode(o.exported_graph));
  extra["shaft_radius_m"] = o.cyl.shaft_radius_m;
  extra["baseline_scale"] = o.baseline_scale;
  if (o.use_ms())
    extra["motion_scale"] = {{"gap_frames", o.ms_gap},
                             {"window", o.ms_window},
                             {"roi_radius_px", o.ms_radius},
                             {"steps", o.ms.steps},
                             {"min_baseline_m", o.ms.min_baseline_m},
                             {"estimates_tried", ev.ms_tried},
                             {"estimates_accepted", ev.ms_accepted}};
  return extra;
}

void write_report(const Options& o, const Evaluation& ev, size_t items) {
  const std::vector<lp::DepthMethodResult> results = method_results(o, ev);
  std::ofstream(o.out + "/depth_eval.json")
      << lp::depth_results_to_json(results, run_description(o, ev, items).dump()) << "\n";
  const std::string md =
      lp::depth_results_to_markdown(results) +
      "\nTip masks: " + (o.tip_seg_model.empty() ? "ground truth" : o.tip_seg_model) +
      "; tool masks (cylinder): " + (o.tool_seg_model.empty() ? "ground truth" : o.tool_seg_model) +
      ".\n";
  std::ofstream(o.out + "/table2.md") << md;
  if (!ev.qual.empty()) {
    cv::Mat sheet;
    cv::vconcat(ev.qual, sheet);
    cv::imwrite(o.out + "/qualitative.png", sheet);
  }
  std::cout << md;
}

int run(const Options& o) {
  if (o.use_net() && o.model.empty())
    throw std::invalid_argument("--depth-model is required for --method net|both");
  o.cyl.validate();
  o.ms.validate();
  fs::create_directories(o.out);
  const Models models = load_models(o);
  const Inputs in = collect_frames(o);
  Evaluation ev;
  evaluate_frames(o, in, models, ev);
  write_report(o, ev, in.items.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"eval_depth", kAbout}, add_options, run);
}
