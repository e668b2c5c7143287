// synth_phantom: the embedded synthetic data sets (SPEC §5).
//   synth_phantom sequences    --out seqs.h5 [--num-sequences 30 --frames 120 --seed 1 ...]
//   synth_phantom segmentation --out DIR     [--train 800 --val 100 --test 200 --seed 1 ...]
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <limits>
#include <random>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/core/progress.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/sim/contact_sheet.hpp"
#include "lapfov/sim/renderer.hpp"
#include "lapfov/sim/scenario.hpp"

namespace fs = std::filesystem;
using namespace lapfov;

namespace {

struct CameraOpts {
  int width = 320, height = 256;
  double hfov_deg = 70.0;
  sim::RenderOptions render_options() const {
    sim::RenderOptions ro;
    ro.camera = core::PinholeCamera::from_hfov(width, height, hfov_deg * M_PI / 180.0);
    return ro;
  }
};

void add_camera_flags(CLI::App* app, CameraOpts& c) {
  app->add_option("--image-width,--width", c.width, "image width [px]")
      ->check(CLI::Range(32, 4096));
  app->add_option("--image-height,--height", c.height, "image height [px]")
      ->check(CLI::Range(32, 4096));
  app->add_option("--hfov-deg", c.hfov_deg, "horizontal field of view [deg]")
      ->check(CLI::Range(20.0, 150.0));
}

// A real laparoscopic frame shown first on a contact sheet, centre-cropped to the phantom's aspect.
sim::SheetItem reference_item(const std::string& path, int width, int height) {
  cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::invalid_argument("cannot read reference image '" + path + "'");
  const double aspect = static_cast<double>(width) / height;
  cv::Rect roi(0, 0, bgr.cols, bgr.rows);
  if (bgr.cols > aspect * bgr.rows) {
    roi.width = static_cast<int>(aspect * bgr.rows);
    roi.x = (bgr.cols - roi.width) / 2;
  } else {
    roi.height = static_cast<int>(bgr.cols / aspect);
    roi.y = (bgr.rows - roi.height) / 2;
  }
  cv::Mat rgb;
  cv::resize(bgr(roi), rgb, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  cv::cvtColor(rgb, rgb, cv::COLOR_BGR2RGB);
  return {rgb, {}, {}, {}, "REAL reference: " + fs::path(path).filename().string()};
}

void write_sheet(std::vector<sim::SheetItem> items, const std::string& path,
                 const std::string& title, const std::string& reference, int width, int height) {
  if (items.empty()) return;
  if (!reference.empty()) items.insert(items.begin(), reference_item(reference, width, height));
  const cv::Mat sheet = sim::contact_sheet(items, 2, title);
  if (!cv::imwrite(path, sheet))
    throw std::runtime_error("cannot write contact sheet '" + path + "'");
  std::cerr << "[synth_phantom] contact sheet: " << path << "\n";
}

// ---------------------------------------------------------------- sequences
struct SeqOpts {
  std::string out;
  int num_sequences = 30;
  int frames = 120;
  int first_index = 0;
  std::uint64_t seed = 1;
  int style = 1;
  double step_mm = 1.0;
  double depth_min_m = 0.045, depth_max_m = 0.155;
  double pose_noise_mm = 0.0, pose_noise_deg = 0.0;
  double noise_scale = 1.0;
  std::string contact_sheet, reference;
  CameraOpts cam;
};

// Tip depth of a rendered frame: the median GT depth inside the tip mask (what eval_depth calls
// tool depth); NaN when no tip is visible.
double tip_depth_m(const sim::RenderOutput& out) {
  std::vector<float> d;
  for (int y = 0; y < out.depth.rows; ++y)
    for (int x = 0; x < out.depth.cols; ++x)
      if (out.tip_mask.at<uint8_t>(y, x)) d.push_back(out.depth.at<float>(y, x));
  if (d.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// A depth range's end, or null when no frame showed the tip (the range is still empty).
nlohmann::json depth_or_null(double lo, double hi, double v) {
  return lo <= hi ? nlohmann::json(v) : nlohmann::json();
}

nlohmann::json sequences_summary(const SeqOpts& o, const sim::SequenceProtocol& pr, double secs,
                                 double tip_min, double tip_max,
                                 const std::array<long, 6>& bin_frames,
                                 const nlohmann::json& index) {
  const long total = static_cast<long>(o.num_sequences) * o.frames;
  return {{"file", o.out},
          {"sequences", o.num_sequences},
          {"frames_total", total},
          {"seconds", secs},
          {"frames_per_second", total / secs},
          {"tip_depth_min_m", depth_or_null(tip_min, tip_max, tip_min)},
          {"tip_depth_max_m", depth_or_null(tip_min, tip_max, tip_max)},
          {"frames_per_tip_depth_bin",
           {{"below_0.04", bin_frames[0]},
            {"0.04-0.08", bin_frames[1]},
            {"0.08-0.12", bin_frames[2]},
            {"0.12-0.16", bin_frames[3]},
            {"above_0.16", bin_frames[4]},
            {"no_tip_visible", bin_frames[5]}}},
          {"image_size", {o.cam.width, o.cam.height}},
          {"step_m", pr.step_m},
          {"noise_scale", o.noise_scale},
          {"sequences_index", index}};
}

int run_sequences(const SeqOpts& o) {
  if (o.out.empty()) throw std::invalid_argument("--out is required");
  sim::RenderOptions ro0 = o.cam.render_options();
  ro0.read_noise *= o.noise_scale;
  ro0.shot_noise *= o.noise_scale;
  ro0.noise = o.noise_scale > 0;
  sim::SequenceProtocol pr;
  pr.frames = o.frames;
  pr.step_m = o.step_mm * 1e-3;
  pr.depth_min_m = o.depth_min_m;
  pr.depth_max_m = o.depth_max_m;
  pr.pose_noise_m = o.pose_noise_mm * 1e-3;
  pr.pose_noise_rad = o.pose_noise_deg * M_PI / 180.0;
  if (!(pr.depth_min_m > 0.02 && pr.depth_max_m > pr.depth_min_m && pr.depth_max_m < 0.3))
    throw std::invalid_argument("depth range must satisfy 0.02 < min < max < 0.3 m");
  if (fs::path(o.out).has_parent_path()) fs::create_directories(fs::path(o.out).parent_path());
  data::SequenceWriter writer(o.out);
  sim::Renderer renderer(ro0);
  core::Progress prog(static_cast<std::int64_t>(o.num_sequences) * o.frames,
                      "synth_phantom sequences", "frames", std::cerr, 2.0);
  std::vector<sim::SheetItem> sheet;
  nlohmann::json index = nlohmann::json::array();
  const auto t0 = std::chrono::steady_clock::now();
  double tip_min = 1e9, tip_max = 0;
  // Frames per tip-depth bin of Table II: <0.04, [0.04,0.08), [0.08,0.12), [0.12,0.16], >0.16, no
  // tip.
  std::array<long, 6> bin_frames{};
  for (int s = 0; s < o.num_sequences; ++s) {
    const int idx = o.first_index + s;
    const auto style =
        o.style == 2 ? sim::TissueStyle::kTrainerPad : sim::TissueStyle::kUterusPhantom;
    const std::uint64_t seq_seed = o.seed * 100003ull + static_cast<std::uint64_t>(idx);
    sim::SequenceScene sc = sim::make_sequence_scene(style, pr, seq_seed);
    char name[32];
    std::snprintf(name, sizeof name, "seq%03d", idx);
    data::SequenceMeta meta = data::camera_sequence_meta(
        name, static_cast<int>(sc.T_base_cam.size()), ro0.camera, pr.T_ee_cam);
    meta.has_depth = meta.has_tip_mask = meta.has_tool_mask = true;
    writer.begin_sequence(meta);
    renderer.mutable_options().exposure = sc.exposure;
    renderer.mutable_options().light_power = sc.light_power;
    // Pipeline: render frame i+1 while frame i is compressed and written.
    std::future<void> pending;
    data::Frame frames[2];
    double seq_tip_min = 1e9, seq_tip_max = 0;
    for (int i = 0; i < meta.num_frames; ++i) {
      sim::RenderOutput out;
      renderer.render(sc.phantom, &sc.tool, sc.T_base_cam[i], seq_seed * 1000 + i, out);
      const double z = tip_depth_m(out);
      if (std::isfinite(z)) {
        seq_tip_min = std::min(seq_tip_min, z);
        seq_tip_max = std::max(seq_tip_max, z);
        ++bin_frames[z < 0.04 ? 0 : z < 0.08 ? 1 : z < 0.12 ? 2 : z <= 0.16 ? 3 : 4];
      } else {
        ++bin_frames[5];
      }
      if (pending.valid()) pending.get();
      data::Frame& f = frames[i % 2];
      f.image = out.image;
      f.depth = out.depth;
      f.tip_mask = out.tip_mask;
      f.tool_mask = out.tool_mask;
      f.T_base_ee = sc.T_base_ee_logged[i];
      f.timestamp_s = i / 30.0;
      pending = std::async(std::launch::async, [&writer, &f] { writer.append(f); });
      if (static_cast<int>(sheet.size()) < 8 && (i == 0 || i == meta.num_frames - 1) &&
          s % 2 == 0 && s < 8)
        sheet.push_back({out.image.clone(), out.depth.clone(), out.tip_mask.clone(),
                         out.tool_mask.clone(), std::string(name) + " frame " + std::to_string(i)});
      prog.advance();
    }
    if (pending.valid()) pending.get();
    writer.end_sequence();
    tip_min = std::min(tip_min, seq_tip_min);
    tip_max = std::max(tip_max, seq_tip_max);
    index.push_back(
        {{"name", name},
         {"frames", meta.num_frames},
         {"seed", seq_seed},
         {"nominal_depth_m", sc.nominal_depth_m},
         {"tip_depth_min_m", depth_or_null(seq_tip_min, seq_tip_max, seq_tip_min)},
         {"tip_depth_max_m", depth_or_null(seq_tip_min, seq_tip_max, seq_tip_max)},
         {"trocar_base", {sc.trocar_base.x(), sc.trocar_base.y(), sc.trocar_base.z()}}});
  }
  writer.close();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const long total = static_cast<long>(o.num_sequences) * o.frames;
  prog.finish();
  std::ofstream(o.out + ".json")
      << sequences_summary(o, pr, secs, tip_min, tip_max, bin_frames, index).dump(2) << "\n";
  std::cerr << "[synth_phantom] wrote " << o.out << ": " << total << " frames in " << secs << " s ("
            << total / secs << " frames/s), ";
  if (tip_min <= tip_max)
    std::cerr << "tip depth " << tip_min << ".." << tip_max << " m\n";
  else
    std::cerr << "no tip visible in any frame\n[synth_phantom] warning: no frame shows the tool "
                 "tip (check --width/--height, --hfov-deg and the depth range)\n";
  if (!o.contact_sheet.empty())
    write_sheet(sheet, o.contact_sheet, "synth_phantom sequences: " + o.out, o.reference,
                o.cam.width, o.cam.height);
  return 0;
}

// ---------------------------------------------------------------- segmentation
struct SegOpts {
  std::string out;
  int train = 800, val = 100, test = 200;
  int phantoms_per_split = 12;
  std::uint64_t seed = 1;
  std::string reference;
  std::string mask = "tip";  // which mask the masks/ folder holds: tip | tool
  CameraOpts cam;
};

void write_split(const std::string& dir, int count, sim::TissueStyle style, std::uint64_t seed,
                 int phantoms, const CameraOpts& cam, bool tool_masks, core::Progress& prog,
                 const std::string& sheet_path, const std::string& sheet_title,
                 const std::string& reference) {
  fs::create_directories(fs::path(dir) / "images");
  fs::create_directories(fs::path(dir) / "masks");
  std::mt19937_64 rng(seed);
  std::vector<sim::Phantom> pool;
  for (int p = 0; p < phantoms; ++p) {
    sim::PhantomOptions po;
    po.style = style;
    po.T_base_phantom = sim::default_T_base_phantom(rng);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    po.body_height_m = 0.02 + 0.02 * u(rng);
    pool.push_back(sim::make_phantom(po, rng()));
  }
  sim::RenderOptions ro = cam.render_options();
  sim::Renderer renderer(ro);
  std::vector<sim::SheetItem> sheet;
  for (int i = 0; i < count; ++i) {
    const sim::Phantom& ph = pool[i % pool.size()];
    sim::ToolState tool = sim::random_tool_on(ph, rng, 0.05);
    const double d = 0.04 + 0.12 * std::uniform_real_distribution<double>(0, 1)(rng);
    const Eigen::Matrix4d T = sim::random_view_of(tool, ph, d, d, cam.hfov_deg * M_PI / 180.0, rng);
    sim::RenderOptions& r = renderer.mutable_options();
    r = ro;
    sim::randomize_lighting(r, d, rng);
    sim::RenderOutput out;
    renderer.render(ph, &tool, T, rng(), out);
    char id[32];
    std::snprintf(id, sizeof id, "%05d", i);
    cv::Mat bgr;
    cv::cvtColor(out.image, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite((fs::path(dir) / "images" / (std::string(id) + ".png")).string(), bgr) ||
        !cv::imwrite((fs::path(dir) / "masks" / (std::string(id) + ".png")).string(),
                     tool_masks ? out.tool_mask : out.tip_mask))
      throw std::runtime_error("cannot write into '" + dir + "'");
    if (sheet.size() < 8) sheet.push_back({out.image, out.depth, out.tip_mask, out.tool_mask, id});
    prog.advance();
  }
  if (!sheet_path.empty())
    write_sheet(sheet, sheet_path, sheet_title, reference, cam.width, cam.height);
}

int run_segmentation(const SegOpts& o) {
  if (o.out.empty()) throw std::invalid_argument("--out is required");
  const int total = o.train + o.val + 2 * o.test;
  if (o.mask != "tip" && o.mask != "tool") throw std::invalid_argument("--mask must be tip|tool");
  const bool tool_masks = o.mask == "tool";
  core::Progress prog(total, "synth_phantom segmentation", "images", std::cerr, 2.0);
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path out(o.out);
  // Disjoint seeds: train/val/set1 use different phantom placements of the Set 1 family;
  // set2 is the other background family.
  write_split((out / "train").string(), o.train, sim::TissueStyle::kUterusPhantom, o.seed * 4 + 0,
              o.phantoms_per_split, o.cam, tool_masks, prog, "", "", "");
  write_split((out / "val").string(), o.val, sim::TissueStyle::kUterusPhantom, o.seed * 4 + 1,
              std::max(2, o.phantoms_per_split / 4), o.cam, tool_masks, prog, "", "", "");
  write_split((out / "set1").string(), o.test, sim::TissueStyle::kUterusPhantom, o.seed * 4 + 2,
              std::max(2, o.phantoms_per_split / 2), o.cam, tool_masks, prog,
              (out / "contact_set1.png").string(), "Set 1 (uterus phantom, varied lighting)",
              o.reference);
  write_split((out / "set2").string(), o.test, sim::TissueStyle::kTrainerPad, o.seed * 4 + 3,
              std::max(2, o.phantoms_per_split / 2), o.cam, tool_masks, prog,
              (out / "contact_set2.png").string(), "Set 2 (other trainer background)", o.reference);
  prog.finish();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json summary = {{"dir", o.out},   {"train", o.train},
                            {"val", o.val},   {"set1", o.test},
                            {"set2", o.test}, {"seconds", secs},
                            {"seed", o.seed}, {"image_size", {o.cam.width, o.cam.height}},
                            {"mask", o.mask}};
  std::ofstream((out / "summary.json").string()) << summary.dump(2) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "synth_phantom: synthetic laparoscopic phantom data with exact ground truth (SPEC §5)",
      "synth_phantom"};
  app.require_subcommand(1);
  lapfov::app::add_config_option(app);
  SeqOpts so;
  auto* seq = app.add_subcommand("sequences", "pose-logged HDF5 sequences (RoboDepth protocol)");
  seq->add_option("--out", so.out, "output HDF5 file")->required();
  seq->add_option("--num-sequences", so.num_sequences, "number of sequences")
      ->check(CLI::Range(1, 100000));
  seq->add_option("--frames", so.frames, "frames per sequence")->check(CLI::Range(2, 100000));
  seq->add_option("--first-index", so.first_index,
                  "index of the first sequence (names seqNNN; with --seed makes placements)");
  seq->add_option("--seed", so.seed, "random seed (deterministic output)");
  seq->add_option("--style", so.style, "background family: 1 uterus phantom, 2 other trainer")
      ->check(CLI::Range(1, 2));
  seq->add_option("--step-mm", so.step_mm, "camera displacement per frame [mm]")
      ->check(CLI::PositiveNumber);
  seq->add_option("--depth-min", so.depth_min_m, "lowest nominal tip depth [m]");
  seq->add_option("--depth-max", so.depth_max_m, "highest nominal tip depth [m]");
  seq->add_option("--pose-noise-mm", so.pose_noise_mm, "std of noise on logged translations [mm]")
      ->check(CLI::NonNegativeNumber);
  seq->add_option("--noise-scale", so.noise_scale,
                  "multiply the sensor's read and shot noise (1 = renderer default, 0 = none)")
      ->check(CLI::NonNegativeNumber);
  seq->add_option("--pose-noise-deg", so.pose_noise_deg, "std of noise on logged rotations [deg]")
      ->check(CLI::NonNegativeNumber);
  seq->add_option("--contact-sheet", so.contact_sheet, "write a contact sheet PNG here");
  seq->add_option("--reference-image", so.reference,
                  "a real frame shown first on the contact sheet");
  add_camera_flags(seq, so.cam);
  SegOpts go;
  auto* seg = app.add_subcommand("segmentation",
                                 "EndoVis-style tip segmentation folders: train, val, set1, set2");
  seg->add_option("--out", go.out, "output directory")->required();
  seg->add_option("--train", go.train, "training images (Set 1 family)")
      ->check(CLI::Range(1, 1000000));
  seg->add_option("--val", go.val, "validation images (Set 1 family)")
      ->check(CLI::Range(1, 1000000));
  seg->add_option("--test", go.test, "test images per set (set1, set2)")
      ->check(CLI::Range(1, 1000000));
  seg->add_option("--phantoms", go.phantoms_per_split, "phantom placements in the training split")
      ->check(CLI::Range(1, 1000));
  seg->add_option("--seed", go.seed, "random seed");
  seg->add_option("--mask", go.mask,
                  "what masks/ holds: tip (clevis + jaws, the segmenter's target) | tool (whole "
                  "instrument, for a shaft segmenter feeding the cylinder baseline)")
      ->check(CLI::IsMember({"tip", "tool"}));
  seg->add_option("--reference-image", go.reference,
                  "a real frame shown first on the contact sheets");
  add_camera_flags(seg, go.cam);
  lapfov::app::mark_paths(*seq, lapfov::app::PathRole::kRead, {"--reference-image"});
  lapfov::app::mark_paths(*seq, lapfov::app::PathRole::kWrite, {"--out", "--contact-sheet"});
  lapfov::app::mark_paths(*seg, lapfov::app::PathRole::kRead, {"--reference-image"});
  lapfov::app::mark_paths(*seg, lapfov::app::PathRole::kWrite, {"--out"});
  return lapfov::app::run_main(app, argc, argv, [&] {
    if (*seq) return run_sequences(so);
    return run_segmentation(go);
  });
}
