// build_heatmap: the paper's domain knowledge (§II-B.1, SPEC §8). Tool-tip positions from a
// segmenter over surgical videos / image folders / HDF5 sequences, bridged by a CSRT tracker,
// accumulated in normalised image coordinates, then a Gaussian KDE normalised to max 1.
//
//   build_heatmap --model weights/seg_real.pt --inputs a.mp4 frames/ seqs.h5 --out heatmap.h5
//   build_heatmap ... --inputs job7.mp4 --partial --out parts/job7.h5   # one job per machine
//   build_heatmap --merge parts/*.h5 --out heatmap.h5                   # later, anywhere
//
// Writes OUT (HDF5, lapfov.heatmap/1), OUT.png (heatmap over a representative frame, the tip
// positions as dots) and OUT.json (frames, detections, bridged, rejected, rates).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/data/frame_source.hpp"
#include "lapfov/data/heatmap_io.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/perception/tip.hpp"
#include "lapfov/planning/heatmap.hpp"
#include "lapfov/planning/tip_track.hpp"

using namespace lapfov;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr char kAbout[] =
    R"(build_heatmap: tool-tip frequency heatmap (the paper's domain knowledge) from surgical videos, image folders or HDF5 sequences -> HDF5 (lapfov.heatmap/1) + PNG + JSON stats)";

struct Options {
  std::string model, out, device = "cpu", size, tip_mode = "largest", png, stats, truth,
                          instruments = "tracked";
  std::vector<std::string> inputs, merge;
  int every = 1, bins = 256, threads = 1, max_frames = 0, field_stop_frames = 0;
  bool partial = false;
  double min_edge_distance = 0.0;
  planning::KdeOptions kde;
  planning::TipTrackOptions track;
  std::vector<data::FramePoint> truth_points;  ///< read from `truth` before any work
};

std::string with_extension(const std::string& path, const std::string& ext) {
  return fs::path(path).replace_extension(ext).string();
}

// --out (and --png / --stats) go into folders that must exist: a typo fails before any work.
void require_output_folders(const Options& o) {
  app::require_parent_folder("--out", o.out);
  app::require_parent_folder("--png", o.png);
  app::require_parent_folder("--stats", o.stats);
}

cv::Size parse_size(const std::string& s) {
  int w = 0, h = 0;
  char x = 0;
  std::istringstream is(s);
  if (!(is >> w >> x >> h) || x != 'x' || w < 2 || h < 2 || !is.eof())
    throw std::invalid_argument("--size must be WIDTHxHEIGHT (e.g. 854x480), got '" + s + "'");
  return {w, h};
}

json stats_json(const data::HeatmapStats& s) {
  const double n = std::max(1L, s.frames_total);
  return {{"frames", s.frames_total},
          {"frames_used", s.frames_used},
          {"detections", s.detections},
          {"bridged", s.bridged},
          {"rejected", s.rejected},
          {"missed", s.missed},
          {"detection_rate", s.detections / n},
          {"segmenter_hit_rate", (s.detections + s.rejected) / n},
          {"bridged_rate", s.bridged / n},
          {"rejected_rate", s.rejected / n},
          {"coverage", s.frames_used / n}};
}

void add_stats(data::HeatmapStats& a, const data::HeatmapStats& b) {
  a.frames_total += b.frames_total;
  a.frames_used += b.frames_used;
  a.detections += b.detections;
  a.bridged += b.bridged;
  a.rejected += b.rejected;
  a.missed += b.missed;
}

// The heatmap against annotated positions (--truth-points): their own density (the KDE options'
// rule on the points themselves), its peak against the heatmap's, and the correlation of the two
// densities at one bandwidth, the truth's (a few annotated frames support only that much detail;
// the correlation of the heatmap as built is reported beside it).
json against_truth(const Options& o, const planning::DensityFit& fit, const data::HeatmapFile& f,
                   const planning::TipHistogram& hist) {
  const cv::Size size(f.image_width, f.image_height);
  planning::TipHistogram th(f.tip_histogram.rows);
  long outside = 0;
  for (const auto& p : o.truth_points) outside += !th.add(planning::normalise_px({p.x, p.y}, size));
  if (th.total() <= 0)
    throw std::invalid_argument(o.truth + ": no truth point lies inside the " +
                                std::to_string(size.width) + "x" + std::to_string(size.height) +
                                " heatmap");
  const planning::DensityFit gt = planning::fit_density(th, size, o.kde);
  planning::KdeOptions same = o.kde;
  same.bandwidth = 0.5 * (gt.bandwidth_u + gt.bandwidth_v);
  const planning::DensityFit at_gt = planning::fit_density(hist, size, same);
  const double diag = std::hypot(size.width, size.height);
  const double err = cv::norm(cv::Point2d(fit.peak_px - gt.peak_px));
  const double r = planning::correlation(at_gt.heatmap, gt.heatmap);
  const double r_built = planning::correlation(fit.heatmap, gt.heatmap);
  std::cerr << "[build_heatmap] against " << th.total() << " truth points (" << o.truth
            << "): peak error " << err << " px (" << 100 * err / diag
            << " % of the diagonal), correlation " << r << " at the truth's bandwidth "
            << same.bandwidth << " (" << r_built << " as built)\n";
  return {{"file", o.truth},
          {"points", th.total()},
          {"points_outside", outside},
          {"peak_px", {gt.peak_px.x, gt.peak_px.y}},
          {"bandwidth", {gt.bandwidth_u, gt.bandwidth_v}},
          {"peak_error_px", err},
          {"peak_error_diag", err / diag},
          {"correlation", r},
          {"correlation_bandwidth", same.bandwidth},
          {"correlation_as_built", r_built}};
}

// The dots of the figure, as --tip-mode and --instruments found them.
std::string tips_label(const Options& o) {
  const bool distal = o.tip_mode == "distal", whole = o.tip_mode == "whole";
  const char* point = distal ? "distal tip" : whole ? "mask centroid" : "tip-blob centroid";
  if (o.instruments == "all") return std::string("every instrument's ") + point + " in every frame";
  return std::string("one tracked ") + point + " per frame";
}

// Fits the density to the accumulated histogram and writes HDF5 + PNG (+ JSON by the caller).
json finish(const Options& o, data::HeatmapFile& f, json report) {
  const std::string stats_path = o.stats.empty() ? with_extension(o.out, ".json") : o.stats;
  report["stats"] = stats_json(f.stats);
  report["sources"] = f.sources;
  report["bins"] = f.tip_histogram.rows;
  const planning::TipHistogram hist = planning::TipHistogram::from_counts(f.tip_histogram);
  if (!f.partial) {
    if (hist.total() <= 0.0)
      throw std::invalid_argument("zero detections: no tip position in " +
                                  std::to_string(f.stats.frames_total) +
                                  " frames, nothing to build a heatmap from (check --seg-model and "
                                  "--inputs)");
    if (!o.size.empty()) {
      const cv::Size s = parse_size(o.size);
      f.image_width = s.width;
      f.image_height = s.height;
    }
    const planning::DensityFit fit =
        planning::fit_density(hist, {f.image_width, f.image_height}, o.kde);
    f.heatmap = fit.heatmap;
    f.bandwidth_u = fit.bandwidth_u;
    f.bandwidth_v = fit.bandwidth_v;
    report["bandwidth"] = {fit.bandwidth_u, fit.bandwidth_v};
    report["peak_px"] = {fit.peak_px.x, fit.peak_px.y};
    report["peak_uv"] = {(fit.peak_px.x + 0.5) / f.image_width,
                         (fit.peak_px.y + 0.5) / f.image_height};
    report["heatmap_size"] = {f.image_width, f.image_height};
    if (!o.truth_points.empty()) report["truth"] = against_truth(o, fit, f, hist);
  }
  // The heatmap first: a figure that cannot be drawn or written loses no work.
  report["partial"] = f.partial;
  report["out"] = o.out;
  data::write_heatmap_file(o.out, f);
  if (!f.partial) {
    // PNG over the representative frame, every tip position drawn at that frame's scale.
    const cv::Mat& rep = f.representative_rgb;
    const cv::Size draw = rep.empty() ? f.heatmap.size() : rep.size();
    std::vector<cv::Point2d> pts;
    std::vector<bool> bridged;
    for (int i = 0; i < f.tip_points.rows; ++i) {
      pts.push_back(planning::denormalise_uv(
          {f.tip_points.at<double>(i, 0), f.tip_points.at<double>(i, 1)}, draw));
      bridged.push_back(f.tip_points.at<double>(i, 3) == 2.0);
    }
    planning::FigureLegend legend;
    legend.tips = std::to_string(pts.size()) + " tips: " + tips_label(o);
    const double sx = double(draw.width) / f.image_width, sy = double(draw.height) / f.image_height;
    for (const auto& p : o.truth_points) legend.truth_px.emplace_back(p.x * sx, p.y * sy);
    legend.truth = "annotated tips (" + fs::path(o.truth).filename().string() + ")";
    const cv::Mat overlay = planning::render_figure(f.heatmap, rep, pts, bridged, legend);
    cv::Mat bgr;
    cv::cvtColor(overlay, bgr, cv::COLOR_RGB2BGR);
    const std::string png = o.png.empty() ? with_extension(o.out, ".png") : o.png;
    if (!cv::imwrite(png, bgr)) throw std::runtime_error(png + ": cannot write PNG");
    report["png"] = png;
  }
  std::ofstream js(stats_path);
  if (!js) throw std::runtime_error(stats_path + ": cannot write");
  js << report.dump(2) << "\n";
  return report;
}

int run_merge(const Options& o) {
  require_output_folders(o);
  data::HeatmapFile acc;
  std::vector<cv::Mat> points;
  for (const auto& p : o.merge) {
    data::HeatmapFile f = data::read_heatmap_file(p);
    if (acc.tip_histogram.empty()) {
      acc.tip_histogram = f.tip_histogram.clone();
      acc.image_width = f.image_width;
      acc.image_height = f.image_height;
      acc.representative_rgb = f.representative_rgb;
    } else {
      if (f.tip_histogram.size() != acc.tip_histogram.size())
        throw data::DataError(p + ": /tip_histogram has " + std::to_string(f.tip_histogram.rows) +
                              " bins, the first file has " +
                              std::to_string(acc.tip_histogram.rows) + "; rebuild with one --bins");
      acc.tip_histogram += f.tip_histogram;
    }
    if (!f.tip_points.empty()) points.push_back(f.tip_points);
    acc.sources.insert(acc.sources.end(), f.sources.begin(), f.sources.end());
    add_stats(acc.stats, f.stats);
  }
  if (!points.empty()) cv::vconcat(points, acc.tip_points);
  acc.partial = o.partial;
  json report{{"mode", "merge"}, {"merged", o.merge}};
  report = finish(o, acc, report);
  std::cerr << "[build_heatmap] merged " << o.merge.size() << " files, " << acc.stats.frames_used
            << " tip positions -> " << o.out << "\n";
  return 0;
}

// Centroids of the components of at least `min_area` pixels (--instruments all, largest rule).
std::vector<planning::TipDetection> component_centroids(const cv::Mat& mask, int min_area) {
  cv::Mat labels, st, c;
  const int n = cv::connectedComponentsWithStats(mask != 0, labels, st, c, 8, CV_32S);
  std::vector<planning::TipDetection> out;
  for (int i = 1; i < n; ++i)
    if (st.at<int>(i, cv::CC_STAT_AREA) >= min_area)
      out.push_back({{c.at<double>(i, 0), c.at<double>(i, 1)}, st.at<int>(i, cv::CC_STAT_AREA)});
  return out;
}

// The field stop of one input, fitted on its first `frames` frames (nullopt: none visible), and
// the frame size it holds for.
std::optional<planning::FieldStop> fit_field_stop(const std::string& input, int frames,
                                                  cv::Size& size) {
  const auto src = data::open_recording(input);
  planning::FieldStopFitter fitter;
  data::SourceFrame f;
  while (fitter.frames() < frames && src->grab({}, f)) {
    if (fitter.frames() > 0 && f.rgb.size() != fitter.size()) break;  // one size per fit
    fitter.add(f.rgb);
  }
  size = fitter.size();
  if (fitter.frames() == 0) return std::nullopt;
  return fitter.fit();
}

int run_build(const Options& o) {
  if (o.every < 1) throw std::invalid_argument("--every must be >= 1");
  if (o.bins < 2 || o.bins > 4096) throw std::invalid_argument("--bins must be in [2, 4096]");
  if (o.model.empty()) throw std::invalid_argument("--seg-model is required to build from inputs");
  o.kde.validate();
  o.track.validate();
  // largest | distal: the tracker picks the mask component (the one nearest the lock, else the
  // largest), exactly as deploy's tip step does; whole: the centroid of every mask pixel.
  const bool whole = o.tip_mode == "whole";
  planning::TipTrackOptions track = o.track;
  if (o.tip_mode == "distal")
    track.rule = planning::TipRule::kDistal;
  else if (o.tip_mode != "largest" && !whole)
    throw std::invalid_argument("--tip-mode must be largest, whole or distal, got '" + o.tip_mode +
                                "'");
  const bool all = o.instruments == "all";
  if (all && whole)
    throw std::invalid_argument("--instruments all needs --tip-mode largest or distal");
  require_output_folders(o);
  // Open every input before the long work so a bad path fails in the first second.
  std::vector<std::unique_ptr<data::FrameSource>> sources;
  long estimate = 0;
  for (const auto& in : o.inputs) {
    sources.push_back(data::open_recording(in));
    estimate += (std::max(0L, sources.back()->frame_count()) + o.every - 1) / o.every;
  }
  perception::set_inference_threads(o.threads);
  const auto seg = perception::SegmentationModel::load(o.model, o.device);

  data::HeatmapFile f;
  planning::TipHistogram hist(o.bins);
  std::vector<double> points;  // u, v, frame, source
  json per_input = json::array();
  long last_index = -1;  // the last frame read (--max-frames: the truth points beyond it drop)
  bool stopped_early = false;  // an input ended at --max-frames
  core::Progress prog(std::max(1L, estimate), "build_heatmap", "frames", std::cerr, 2.0);
  for (size_t k = 0; k < sources.size(); ++k) {
    data::FrameSource& src = *sources[k];
    planning::TipTracker tracker(track);
    // The input's circular field stop, fitted on its first frames (a second pass over them); it
    // holds for the input's frames of that size, every sequence of a file (one camera).
    std::optional<planning::FieldStop> stop, frame_stop;
    cv::Size stop_size;
    if (o.field_stop_frames > 0 && track.rule == planning::TipRule::kDistal)
      stop = fit_field_stop(o.inputs[k], o.field_stop_frames, stop_size);
    data::HeatmapStats s;
    data::SourceFrame frame;
    const cv::Mat& rgb = frame.rgb;
    const long mid = std::max(0L, src.frame_count()) / 2;
    cv::Size size0;
    int segment = 0;
    bool first = true;
    auto next = [&] {
      for (int i = 0; !first && i < o.every - 1; ++i)
        if (!src.skip()) return false;
      return src.grab({}, frame);
    };
    while ((o.max_frames <= 0 || s.frames_total < o.max_frames) && next()) {
      if (first) size0 = rgb.size();
      if (first || rgb.size() != size0 || frame.segment != segment) {
        tracker.reset();  // mixed sizes, new sequence (the field stop too: set again)
        frame_stop = rgb.size() == stop_size ? stop : std::nullopt;
        tracker.set_field_stop(frame_stop);
      }
      segment = frame.segment;
      first = false;
      ++s.frames_total;
      const long index = frame.index;
      last_index = std::max(last_index, index);
      // A copy: the source reuses its frame buffer.
      if (k == 0 && (f.representative_rgb.empty() || index <= mid))
        rgb.copyTo(f.representative_rgb);
      const cv::Mat mask = seg.predict_mask(rgb);
      if (all) {  // every instrument's tip, no tracking
        const int min_area = static_cast<int>(std::ceil(track.min_area_frac * rgb.total()));
        const double edge_px = o.min_edge_distance * std::hypot(rgb.cols, rgb.rows);
        const auto tips = track.rule == planning::TipRule::kDistal
                              ? planning::distal_tip_points(mask, min_area, frame_stop, edge_px)
                              : component_centroids(mask, min_area);
        int used = 0;
        for (const auto& t : tips) {
          if (t.area_px > track.max_area_frac * rgb.total()) continue;
          const cv::Point2d uv = planning::normalise_px(t.px, rgb.size());
          if (!hist.add(uv)) continue;
          ++used;
          points.insert(points.end(), {uv.x, uv.y, static_cast<double>(index), 1.0});
        }
        ++(used > 0 ? s.detections : s.missed);
        s.frames_used += used > 0;
        prog.advance(1, "det " + std::to_string(s.detections));
        continue;
      }
      planning::TipObservation obs;
      if (whole) {
        const auto tip = perception::tip_point(mask, perception::TipMode::kWholeMask);
        obs = tracker.update(
            rgb, tip ? std::optional(planning::TipDetection{tip->px, tip->area_px}) : std::nullopt,
            o.every);
      } else {
        obs = tracker.update_mask(rgb, mask, o.every);
      }
      if (obs.rejected_detection) ++s.rejected;
      if (obs.source == planning::TipSource::kNone) {
        ++s.missed;
      } else {
        const cv::Point2d uv = planning::normalise_px(obs.px, rgb.size());
        if (hist.add(uv)) {
          ++s.frames_used;
          const bool by_tracker = obs.source == planning::TipSource::kTracker;
          ++(by_tracker ? s.bridged : s.detections);
          points.insert(points.end(),
                        {uv.x, uv.y, static_cast<double>(index), by_tracker ? 2.0 : 1.0});
        } else {
          ++s.missed;
        }
      }
      prog.advance(1, "det " + std::to_string(s.detections) + " bridged " +
                          std::to_string(s.bridged) + " rejected " + std::to_string(s.rejected));
    }
    if (s.frames_total == 0) throw data::DataError(o.inputs[k] + ": no decodable frames");
    stopped_early = stopped_early || (o.max_frames > 0 && s.frames_total >= o.max_frames);
    if (k == 0) {
      f.image_width = size0.width;
      f.image_height = size0.height;
    }
    f.sources.push_back(o.inputs[k]);
    add_stats(f.stats, s);
    json j = stats_json(s);
    j["input"] = o.inputs[k];
    j["image_size"] = {size0.width, size0.height};
    if (stop)
      j["field_stop"] = {{"centre_px", {stop->centre_px.x, stop->centre_px.y}},
                         {"radius_px", stop->radius_px},
                         {"rms_px", stop->rms_px}};
    else if (o.field_stop_frames > 0)
      j["field_stop"] = nullptr;  // none found: the image border
    per_input.push_back(j);
  }
  prog.finish();
  f.tip_histogram = hist.counts().clone();
  if (!points.empty())
    f.tip_points = cv::Mat(static_cast<int>(points.size() / 4), 4, CV_64FC1, points.data()).clone();
  f.partial = o.partial;
  if (o.partial && hist.total() <= 0.0)
    std::cerr << "[build_heatmap] warning: zero detections in this partial result\n";
  json report{{"mode", "build"},
              {"model", o.model},
              {"every", o.every},
              {"inputs", per_input},
              {"seconds", prog.elapsed_s()},
              {"fps", f.stats.frames_total / std::max(1e-9, prog.elapsed_s())}};
  // --max-frames stopped before the end: only the truth points of frames that were read count.
  Options scored = o;
  if (stopped_early && !o.truth_points.empty()) {
    scored.truth_points.clear();
    for (const auto& p : o.truth_points)
      if (p.frame <= last_index) scored.truth_points.push_back(p);
    report["truth_points_unread"] = o.truth_points.size() - scored.truth_points.size();
    if (scored.truth_points.empty())
      std::cerr << "[build_heatmap] warning: every --truth-points point is of a frame after the "
                << last_index + 1 << " read (--max-frames): nothing to score against\n";
  }
  report = finish(scored, f, report);
  const json& st = report["stats"];
  std::cerr << "[build_heatmap] " << f.stats.frames_total << " frames: detections "
            << f.stats.detections << " (" << st["detection_rate"].get<double>() * 100
            << "%), bridged " << f.stats.bridged << " (" << st["bridged_rate"].get<double>() * 100
            << "%), rejected " << f.stats.rejected << ", missed " << f.stats.missed << " -> "
            << o.out << "\n";
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  lapfov::app::add_option_rows(
      app, {{"--seg-model,--model", &o.model,
             "segmenter (TorchScript + .json card), e.g. weights/seg_real.pt"},
            {"--inputs", &o.inputs,
             "videos, image folders and/or HDF5 sequence files (all their sequences)"},
            {"--merge", &o.merge,
             "instead of --inputs: heatmap files (partial or complete) to merge exactly"}});
  app.add_option("--out", o.out, "output heatmap HDF5; OUT.png and OUT.json beside it")->required();
  lapfov::app::add_option_rows(
      app,
      {{"--partial", &o.partial,
        "write only the tip histogram and stats (no density fit), for --merge later"},
       {"--every", &o.every, "use every N-th frame"},
       {"--max-frames", &o.max_frames, "stop each input after this many used frames (0 = all)"},
       {"--size", &o.size, "heatmap size WIDTHxHEIGHT [px] (default: first input's frames)"},
       {"--bins", &o.bins, "tip histogram bins per axis over normalised coordinates"},
       {"--bandwidth", &o.kde.bandwidth,
        "KDE kernel std in normalised units (fraction of width/height); 0 = normal-reference rule "
        "per axis"},
       {"--bandwidth-scale", &o.kde.bandwidth_scale, "multiplies the rule's bandwidth"},
       {"--min-bandwidth", &o.kde.min_bandwidth, "floor on the rule's bandwidth [normalised]"},
       {"--tip-mode", &o.tip_mode,
        "tip point from the mask, on the component nearest the last tip (else the largest, SPEC "
        "§6), as deploy finds it: largest (its centroid) | distal (its farthest point from where "
        "it enters the image: for whole-instrument masks) | whole (centroid of all pixels)"},
       {"--field-stop", &o.field_stop_frames,
        "with --tip-mode distal: fit each input's circular field stop on its first N frames and "
        "measure where instruments enter from it (and from the image border where it leaves the "
        "frame); 0 = from the image border"},
       {"--min-edge-distance", &o.min_edge_distance,
        "with --instruments all and --tip-mode distal: drop a tip closer than this to the edge "
        "of the view [fraction of the image diagonal, < 0.5] (an instrument's end on the edge is "
        "where it leaves the view, not its tip); 0 = keep every tip"}});
  app.add_option("--instruments", o.instruments,
                 "tracked: one tip per frame, the tracked instrument's, as deploy follows it | "
                 "all: every instrument's tip in every frame (no tracking; with distal, merged "
                 "masks of crossing instruments are split by where each enters the view)")
      ->check(CLI::IsMember({"tracked", "all"}));
  lapfov::app::add_option_rows(
      app, {{"--max-jump", &o.track.max_jump_diag_per_frame,
             "reject a tip farther than this from the last one [fraction of the image diagonal per "
             "frame]; 0 = off"},
            {"--reacquire-after", &o.track.reacquire_after,
             "accept again after this many consecutive rejected jumps"},
            {"--min-area-frac", &o.track.min_area_frac,
             "reject tip blobs smaller than this share of the image"},
            {"--max-area-frac", &o.track.max_area_frac,
             "reject tip blobs larger than this share of the image"},
            {"--max-bridge", &o.track.max_bridge_frames,
             "frames the CSRT tracker may bridge after the last detection; 0 = no tracker"},
            {"--box", &o.track.box_diag, "tracker box side [fraction of the image diagonal]"}});
  lapfov::app::add_compute_options(app, o.threads, &o.device);
  lapfov::app::add_option_rows(
      app,
      {{"--truth-points", &o.truth,
        "CSV of annotated positions (header frame,x,y; pixels of the frames; every point counts, "
        "whatever --every, but those of frames --max-frames left unread): report the heatmap's "
        "peak error and correlation against their density"},
       {"--png", &o.png, "PNG path (default OUT.png)"},
       {"--stats", &o.stats, "JSON stats path (default OUT.json)"}});
  app::mark_paths(app, app::PathRole::kRead,
                  {"--seg-model", "--inputs", "--merge", "--truth-points"});
  app::mark_paths(app, app::PathRole::kWrite, {"--out", "--png", "--stats"});
}

int run(const Options& opt) {
  Options o = opt;
  // Every option checked before any work: a typo must not cost a pass over the videos.
  if (!o.size.empty()) (void)parse_size(o.size);
  if (o.partial && !o.truth.empty())
    throw std::invalid_argument(
        "--truth-points scores the finished heatmap: not with --partial (give it to --merge)");
  planning::check_field_stop_frames(o.field_stop_frames, o.tip_mode == "distal");
  if (!(o.min_edge_distance >= 0.0 && o.min_edge_distance < 0.5))
    throw std::invalid_argument("--min-edge-distance must be in [0, 0.5)");
  if (o.min_edge_distance > 0.0 && (o.tip_mode != "distal" || o.instruments != "all"))
    throw std::invalid_argument(
        "--min-edge-distance is for --tip-mode distal --instruments all (--min-edge-distance 0 "
        "otherwise)");
  if (!o.truth.empty()) {
    if (!o.size.empty())
      throw std::invalid_argument("--truth-points are pixels of the frames: not with --size");
    o.truth_points = data::read_point_csv(o.truth);  // before any work
  }
  if (!o.merge.empty() && !o.inputs.empty())
    throw std::invalid_argument("give either --inputs or --merge, not both");
  if (!o.merge.empty()) return run_merge(o);
  if (o.inputs.empty())
    throw std::invalid_argument(
        "empty input list: give --inputs VIDEO|DIR|SEQ.h5 ... (or --merge)");
  return run_build(o);
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"build_heatmap", kAbout}, add_options, run);
}
