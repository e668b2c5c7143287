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
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Evaluate tool-tip depth as in the paper's Table II: AbsRel and RMSE per GT tip-depth bin\n"
      "[0.04,0.08), [0.08,0.12), [0.12,0.16] m and overall (mean ± std over frames), dense\n"
      "AbsRel/RMSE/delta<1.25 (inside the scope's image circle), and time per frame, for RoboDepth "
      "(--model) and the cylinder\n"
      "baseline on the same frames. Tip depth = median of the depth map inside the tip mask\n"
      "(ground-truth tip masks, or --tip-seg-model's; the cylinder fits the GT tool mask's\n"
      "edges, or --tool-seg-model's). Writes OUT/depth_eval.json, OUT/table2.md,\n"
      "OUT/per_frame.csv and OUT/qualitative.png.",
      "eval_depth"};
  lapfov::app::add_config_option(app);
  std::vector<std::string> data;
  std::string model, out, method = "both", device = "cpu", tip_seg_model, tool_seg_model;
  double baseline_scale = 1.0;
  int every = 1, max_frames = 0, threads = 1, num_qualitative = 4, ms_gap = 0, ms_window = 15,
      ms_radius = 0;
  lp::MotionScaleOptions ms;
  lp::CylinderOptions cyl;
  std::vector<double> edges = lp::default_depth_bin_edges();
  app.add_option("--model", model, "RoboDepth TorchScript model (card beside it)");
  app.add_option("--data", data, "sequence file(s) with depth + tip_mask + tool_mask")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--method", method, "net | cylinder | both")
      ->check(CLI::IsMember({"net", "cylinder", "both"}))
      ->capture_default_str();
  app.add_option("--every", every, "use every k-th frame")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-frames", max_frames, "stop after this many frames (0 = all)")
      ->capture_default_str();
  app.add_option("--shaft-radius", cyl.shaft_radius_m,
                 "instrument shaft radius for the cylinder baseline [m]")
      ->capture_default_str();
  app.add_option("--baseline-scale", baseline_scale,
                 "run the cylinder baseline on masks resized by this factor (0.5 = the CPU model's "
                 "160x128)")
      ->check(CLI::Range(0.1, 1.0))
      ->capture_default_str();
  app.add_option("--tip-seg-model", tip_seg_model,
                 "tip segmenter (TorchScript + card): its predicted tip mask selects the pixels of "
                 "both methods instead of the GT tip mask (the GT mask still gives the GT depth)");
  app.add_option("--tool-seg-model", tool_seg_model,
                 "whole-instrument segmenter: the cylinder fits its predicted mask's edges instead "
                 "of the GT tool mask's");
  app.add_option("--bins", edges, "tip-depth bin edges [m]")->capture_default_str();
  app.add_option("--threads", threads, "LibTorch intra-op threads (0 = LibTorch default)")
      ->capture_default_str();
  app.add_option("--device", device, "cpu | cuda[:N]")->capture_default_str();
  app.add_option("--qualitative", num_qualitative, "frames in qualitative.png")
      ->capture_default_str();
  app.add_option("--motion-scale-gap", ms_gap,
                 "also report 'RoboDepth + motion scale' (beyond the paper): the network's depth "
                 "times a scale estimated online from frame i-GAP warped into frame i with the "
                 "logged poses (running median per sequence, causal); 0 = off")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--motion-scale-window", ms_window,
                 "estimates in the running median of the motion scale")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--motion-scale-roi", ms_radius,
                 "score the motion scale only on the tissue within this radius of the tip mask "
                 "[px at the file's resolution], the instrument excluded; 0 = whole image")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--motion-scale-steps", ms.steps, "log-spaced scale candidates in [0.5, 2]")
      ->capture_default_str();
  app.add_option("--motion-scale-min-baseline", ms.min_baseline_m,
                 "camera translations shorter than this give no motion-scale estimate [m]")
      ->capture_default_str();

  return lapfov::app::run_main(app, argc, argv, [&]() {
    const bool use_net = method != "cylinder", use_cyl = method != "net";
    if (use_net && model.empty())
      throw std::invalid_argument("--model is required for --method net|both");
    cyl.validate();
    ms.validate();
    const bool use_ms = use_net && ms_gap > 0;
    fs::create_directories(out);
    std::unique_ptr<lp::DepthPredictor> net;
    if (use_net) {
      if (threads > 0) lp::set_inference_threads(threads);
      net = std::make_unique<lp::DepthPredictor>(model, device);
    }
    std::optional<lp::SegmentationModel> tip_seg, tool_seg;
    if (!tip_seg_model.empty()) tip_seg.emplace(lp::SegmentationModel::load(tip_seg_model, device));
    if (!tool_seg_model.empty())
      tool_seg.emplace(lp::SegmentationModel::load(tool_seg_model, device));
    std::vector<ld::SequenceFile> files;
    struct Item {
      int file;
      std::string seq;
      int frame;
    };
    std::vector<Item> items;
    for (size_t f = 0; f < data.size(); ++f) {
      files.emplace_back(data[f]);
      for (const auto& name : files.back().names()) {
        const auto& m = files.back().meta(name);
        if (!m.has_depth || !m.has_tip_mask || (use_cyl && !m.has_tool_mask))
          throw std::invalid_argument(data[f] + ": /sequences/" + name + ": needs depth, tip_mask" +
                                      (use_cyl ? " and tool_mask" : "") + " for evaluation");
        for (int i = 0; i < m.num_frames; i += every)
          items.push_back({static_cast<int>(f), name, i});
      }
    }
    if (max_frames > 0 && static_cast<int>(items.size()) > max_frames) {
      std::vector<Item> sub;  // spread evenly over all sequences
      for (int k = 0; k < max_frames; ++k) sub.push_back(items[k * items.size() / max_frames]);
      items = sub;
    }
    lp::DepthMethodResult rn, rc, rm;
    rn.method = "RoboDepth";
    rm.method = "RoboDepth + motion scale (ours, beyond the paper)";
    std::vector<lp::TipDepthSample> sm;
    std::map<std::string, lp::MotionScaleTracker> trackers;
    double tms = 0;
    int ms_accepted = 0, ms_tried = 0;
    rc.method = "Cylinder (Doignon 2007)";
    std::vector<lp::TipDepthSample> sn, sc;
    lp::DenseDepthAccumulator dense(0.01, 1.0);
    double tn = 0, tcyl = 0;
    lapfov::app::CsvWriter csv(out + "/per_frame.csv",
                               {"file", "sequence", "frame", "gt_tip_m", "net_tip_m", "cyl_tip_m",
                                "net_s", "cyl_s", "motion_scale", "net_ms_tip_m"});
    std::vector<cv::Mat> qual;
    const int qual_every =
        std::max<int>(1, static_cast<int>(items.size()) / std::max(1, num_qualitative));
    lapfov::core::Progress prog(static_cast<int64_t>(items.size()), "eval_depth", "frames",
                                std::cout, 5.0);
    int skipped_no_tip = 0;
    std::map<std::string, cv::Mat> fov_cache;
    for (size_t k = 0; k < items.size(); ++k) {
      const auto& it = items[k];
      const ld::Frame fr = files[it.file].read_frame(it.seq, it.frame);
      const auto& meta = files[it.file].meta(it.seq);
      const double gt = lp::median_in_mask(fr.depth, fr.tip_mask);
      if (!std::isfinite(gt)) {  // tip out of view in this frame
        ++skipped_no_tip;
        prog.advance();
        continue;
      }
      double pn = NAN, pc = NAN, pm = NAN, dtn = 0, dtc = 0, scale_now = NAN;
      // Masks the methods work from: ground truth, or the segmenters' predictions (their time is
      // not counted in either method's time per frame).
      const cv::Mat tip_mask = tip_seg ? tip_seg->predict_mask(fr.image) : fr.tip_mask;
      const cv::Mat tool_mask = tool_seg ? tool_seg->predict_mask(fr.image) : fr.tool_mask;
      cv::Mat dmap;
      lp::CylinderFit fit;
      if (use_net) {
        const auto t0 = std::chrono::steady_clock::now();
        dmap = net->predict(fr.image);
        pn = lp::median_in_mask(dmap, tip_mask);
        dtn = seconds_since(t0);
        tn += dtn;
        ++rn.frames;
        // Dense metrics inside the scope's image circle only (the black border has GT depth but
        // no image, and is masked out of training).
        auto fov = fov_cache.find(std::to_string(it.file) + "/" + it.seq);
        if (fov == fov_cache.end()) {
          std::vector<cv::Mat> frames;
          for (int i : {0, meta.num_frames / 2, meta.num_frames - 1})
            frames.push_back(
                files[it.file].read_frame(it.seq, i, ld::FrameFields::image_only()).image);
          fov = fov_cache
                    .emplace(std::to_string(it.file) + "/" + it.seq,
                             lp::scope_fov_mask(frames, meta.width, meta.height))
                    .first;
        }
        dense.add(dmap, fr.depth, fov->second);
        if (std::isfinite(pn))
          sn.push_back({gt, pn});
        else
          ++rn.failures;
        if (use_ms) {
          // Online and causal: frame i-gap and frame i, their logged poses, this frame's depth.
          const auto t1 = std::chrono::steady_clock::now();
          const std::string key = std::to_string(it.file) + "/" + it.seq;
          auto& tracker = trackers.try_emplace(key, ms_window).first->second;
          if (it.frame >= ms_gap) {
            const ld::Frame src =
                files[it.file].read_frame(it.seq, it.frame - ms_gap, ld::FrameFields::image_only());
            const Eigen::Matrix4d T_m_n = lapfov::core::inverse(src.T_base_ee * meta.T_ee_cam) *
                                          (fr.T_base_ee * meta.T_ee_cam);
            const cv::Mat roi =
                ms_radius > 0 ? lp::tip_neighbourhood(tip_mask, tool_mask, ms_radius) : cv::Mat();
            const auto e = lp::estimate_motion_scale(dmap, fr.image, src.image, meta.K, T_m_n,
                                                     fov->second, ms, roi);
            ++ms_tried;
            if (e.ok) ++ms_accepted;
            tracker.add(e);
          }
          scale_now = tracker.scale();
          pm = pn * scale_now;
          tms += dtn + seconds_since(t1);
          ++rm.frames;
          if (std::isfinite(pm))
            sm.push_back({gt, pm});
          else
            ++rm.failures;
        }
      }
      if (use_cyl) {
        const auto t0 = std::chrono::steady_clock::now();
        if (baseline_scale == 1.0) {
          fit = lp::estimate_tool_cylinder(tool_mask, tip_mask, meta.K, cyl);
        } else {
          // The baseline at another resolution (e.g. the network's): masks area-resampled and
          // re-thresholded, intrinsics scaled about pixel centres.
          const int w = static_cast<int>(std::lround(meta.width * baseline_scale));
          const int h = static_cast<int>(std::lround(meta.height * baseline_scale));
          cv::Mat tool, tip;
          cv::resize(tool_mask > 0, tool, cv::Size(w, h), 0, 0, cv::INTER_AREA);
          cv::resize(tip_mask > 0, tip, cv::Size(w, h), 0, 0, cv::INTER_AREA);
          Eigen::Matrix3d Ks = meta.K;
          Ks.row(0) *= static_cast<double>(w) / meta.width;
          Ks.row(1) *= static_cast<double>(h) / meta.height;
          Ks(0, 2) = (meta.K(0, 2) + 0.5) * w / meta.width - 0.5;
          Ks(1, 2) = (meta.K(1, 2) + 0.5) * h / meta.height - 0.5;
          fit = lp::estimate_tool_cylinder(tool > 127, tip > 127, Ks, cyl);
        }
        dtc = seconds_since(t0);
        tcyl += dtc;
        ++rc.frames;
        if (fit.ok) {
          pc = fit.tip_depth_m;
          sc.push_back({gt, pc});
        } else {
          ++rc.failures;
        }
      }
      csv.row_text({data[it.file], it.seq, std::to_string(it.frame), std::to_string(gt),
                    std::to_string(pn), std::to_string(pc), std::to_string(dtn),
                    std::to_string(dtc), std::to_string(scale_now), std::to_string(pm)});
      if (num_qualitative > 0 && static_cast<int>(k) % qual_every == 0 &&
          static_cast<int>(qual.size()) < num_qualitative) {
        cv::Mat bgr;
        cv::cvtColor(fr.image, bgr, cv::COLOR_RGB2BGR);
        std::vector<cv::Mat> row{bgr, colour_depth(fr.depth, 0.03, 0.2)};
        if (!dmap.empty()) row.push_back(colour_depth(dmap, 0.03, 0.2));
        if (use_cyl) {
          cv::Mat c = bgr.clone();
          if (fit.ok) {
            // Reproject the estimated axis (the paper's Fig. 5 black line).
            const Eigen::Vector3d a = fit.axis_point_cam - 0.1 * fit.axis_dir_cam,
                                  b = fit.axis_point_cam + 0.1 * fit.axis_dir_cam;
            auto proj = [&](const Eigen::Vector3d& p) {
              const Eigen::Vector3d q = meta.K * p;
              return cv::Point(static_cast<int>(q.x() / q.z()), static_cast<int>(q.y() / q.z()));
            };
            if (a.z() > 0 && b.z() > 0) cv::line(c, proj(a), proj(b), cv::Scalar(0, 0, 0), 2);
          }
          row.push_back(c);
        }
        std::ostringstream label;
        label << it.seq << "/" << it.frame << " GT " << std::fixed << std::setprecision(1)
              << gt * 1e3 << " mm, net " << pn * 1e3 << " mm, cyl " << pc * 1e3 << " mm";
        cv::Mat strip;
        cv::hconcat(row, strip);
        cv::putText(strip, label.str(), {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1,
                    cv::LINE_AA);
        qual.push_back(strip);
      }
      prog.advance();
    }
    prog.finish();
    std::vector<lp::DepthMethodResult> results;
    if (use_net) {
      rn.tip = lp::tip_depth_report(sn, edges);
      rn.dense = dense.result();
      rn.time_per_frame_s = rn.frames ? tn / rn.frames : 0.0;
      results.push_back(rn);
    }
    if (use_ms) {
      rm.tip = lp::tip_depth_report(sm, edges);
      rm.time_per_frame_s = rm.frames ? tms / rm.frames : 0.0;
      results.push_back(rm);
    }
    if (use_cyl) {
      rc.tip = lp::tip_depth_report(sc, edges);
      rc.time_per_frame_s = rc.frames ? tcyl / rc.frames : 0.0;
      results.push_back(rc);
    }
    nlohmann::json extra;
    extra["data"] = data;
    extra["model"] = model;
    extra["tip_mask_source"] = tip_seg_model.empty() ? "ground truth" : tip_seg_model;
    extra["tool_mask_source"] = tool_seg_model.empty() ? "ground truth" : tool_seg_model;
    extra["every"] = every;
    extra["frames_evaluated"] = items.size() - skipped_no_tip;
    extra["frames_without_tip"] = skipped_no_tip;
    extra["torch_threads"] = threads;
    extra["shaft_radius_m"] = cyl.shaft_radius_m;
    extra["baseline_scale"] = baseline_scale;
    if (use_ms)
      extra["motion_scale"] = {{"gap_frames", ms_gap},
                               {"window", ms_window},
                               {"roi_radius_px", ms_radius},
                               {"steps", ms.steps},
                               {"min_baseline_m", ms.min_baseline_m},
                               {"estimates_tried", ms_tried},
                               {"estimates_accepted", ms_accepted}};
    std::ofstream(out + "/depth_eval.json")
        << lp::depth_results_to_json(results, extra.dump()) << "\n";
    const std::string md =
        lp::depth_results_to_markdown(results) +
        "\nTip masks: " + (tip_seg_model.empty() ? "ground truth" : tip_seg_model) +
        "; tool masks (cylinder): " + (tool_seg_model.empty() ? "ground truth" : tool_seg_model) +
        ".\n";
    std::ofstream(out + "/table2.md") << md;
    if (!qual.empty()) {
      cv::Mat sheet;
      cv::vconcat(qual, sheet);
      cv::imwrite(out + "/qualitative.png", sheet);
    }
    std::cout << md;
    return 0;
  });
}
