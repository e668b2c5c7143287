// train_seg: trains the UNet11 tool-tip segmenter (paper §II-A.1, §III-A) on an EndoVis-style
// folder and exports the best model as TorchScript + model card. Rerunning the same command
// resumes an interrupted run from its last checkpoint (--no-resume starts over).
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/csv.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/plot.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/data/segmentation_folder.hpp"
#include "lapfov/perception/seg_train.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;
namespace ld = lapfov::data;

namespace {

constexpr char kAbout[] =
    R"(Train the UNet11 tool-tip segmenter (paper Sec. II-A.1) on an EndoVis-style folder.
DATA is either a folder with train/ and val/ segmentation sets (as written by
`synth_phantom segmentation`), or one segmentation set split with --holdout-last.
Writes OUT/model.pt + OUT/model.json (best validation IoU, TorchScript), curve.csv/png,
train_summary.json and OUT/checkpoint/. Rerunning the same command resumes. Data-parallel:
launch N copies with torchrun's variables (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT); see
docs/training.md.)";

void write_curves(const std::vector<lp::SegEpochRecord>& h, const fs::path& out) {
  lapfov::app::CsvWriter csv((out / "curve.csv").string(),
                             {"epoch", "train_loss", "train_ce", "train_lovasz", "train_gdl",
                              "val_loss", "val_iou", "val_dice", "val_itpa", "epoch_time_s"});
  lapfov::app::Series tl{"train loss", {}, {}, 0x1f77b4}, vl{"val loss", {}, {}, 0xff7f0e};
  lapfov::app::Series iou{"val IoU", {}, {}, 0x2ca02c}, dice{"val Dice", {}, {}, 0x9467bd},
      itpa{"val ITPA", {}, {}, 0xd62728};
  for (const auto& r : h) {
    csv.row({double(r.epoch), r.train_loss, r.train_ce, r.train_lovasz, r.train_gdl, r.val_loss,
             r.val_iou, r.val_dice, r.val_itpa, r.epoch_time_s});
    for (auto* s : {&tl, &vl, &iou, &dice, &itpa}) s->x.push_back(r.epoch);
    tl.y.push_back(r.train_loss);
    vl.y.push_back(r.val_loss);
    iou.y.push_back(r.val_iou);
    dice.y.push_back(r.val_dice);
    itpa.y.push_back(r.val_itpa);
  }
  lapfov::app::Figure fig;
  fig.title = "train_seg: " + out.string();
  fig.xlabel = "epoch";
  fig.panels = {{"loss (0.1 CE + 0.1 Lovasz + 0.8 GDL)", {tl, vl}, true},
                {"validation", {iou, dice, itpa}}};
  lapfov::app::save_plot(fig, (out / "curve.png").string());
}

struct Options {
  std::string data_dir, out_dir;
  std::string paste_dir;
  int holdout_last = 0, holdout_gap = 0, max_train = 0;
  lp::SegTrainOptions train;
};

void add_training_options(CLI::App& app, Options& opt) {
  lp::SegTrainOptions& o = opt.train;
  app.add_option("--data", opt.data_dir, "dataset folder (train/ + val/, or one set)")->required();
  app.add_option("--out", opt.out_dir, "output folder")->required();
  app.add_option("--holdout-last", opt.holdout_last,
                 "DATA is one set: validate on its last N ids (sorted), train on the rest")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--holdout-gap", opt.holdout_gap,
                 "with --holdout-last: leave out the G ids before the held-out block as well, so "
                 "that no training frame neighbours a held-out one in time")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--paste-sources", opt.paste_dir,
                 "segmentation set (or a folder with train/) whose instruments --aug-paste-p "
                 "pastes, e.g. phantom renders with whole-instrument masks (default: the "
                 "training images themselves)");
  app.add_option("--max-train-images", opt.max_train,
                 "use only the first N training images (0 = all)")
      ->check(CLI::NonNegativeNumber);
  lapfov::app::add_option_rows(
      app, {{"--width-mult", &o.width_mult, "UNet11 channel width multiplier (1 = TernausNet)"},
            {"--batch-norm,!--no-batch-norm", &o.batch_norm, "BatchNorm after every conv"},
            {"--input-height", &o.input_height, "network input height [px], multiple of 32"},
            {"--input-width", &o.input_width, "network input width [px], multiple of 32"},
            {"--epochs", &o.epochs, "epochs"},
            {"--batch-size", &o.batch_size, "batch size"},
            {"--lr", &o.lr, "Adam learning rate"},
            {"--beta1", &o.beta1, "Adam beta1"},
            {"--beta2", &o.beta2, "Adam beta2"},
            {"--weight-decay", &o.weight_decay, "Adam weight decay"},
            {"--w-ce", &o.w_ce, "loss weight of cross entropy"},
            {"--w-lovasz", &o.w_lovasz, "loss weight of Lovasz-softmax"},
            {"--w-gdl", &o.w_gdl, "loss weight of generalized Dice"},
            {"--seed", &o.seed, "random seed (init, order, augmentation)"}});
  lapfov::app::add_compute_options(app, o.threads, &o.device);
  app.add_option("--dist-timeout", o.distributed.timeout_s,
                 "data-parallel: give up on a collective (a dead or hung rank) after this [s]")
      ->check(CLI::PositiveNumber);
  lapfov::app::add_option_rows(
      app,
      {{"--checkpoint-every", &o.checkpoint_every_batches,
        "checkpoint every N batches (and at every epoch end)"},
       {"--keep-best,!--keep-last", &o.keep_best,
        "export the epoch with the best validation IoU (default) or the last epoch"},
       {"--init-model", &o.init_model, "TorchScript model (with card) to start from: fine-tuning"},
       {"--stop-after-batches", &o.stop_after_batches,
        "stop after N batches in this call, as if killed (for testing resume)"}});
  lapfov::app::add_resume_flag(app, o.resume);
}

void add_augment_options(CLI::App& app, lp::SegTrainOptions& o) {
  auto& a = o.augment;
  app.add_flag("--augment,!--no-augment", a.enabled, "training augmentation");
  lapfov::app::add_option_rows(
      app,
      {{"--aug-hflip", &a.hflip_p, "horizontal flip probability"},
       {"--aug-vflip", &a.vflip_p, "vertical flip probability"},
       {"--aug-scale-min", &a.scale_min, "min zoom"},
       {"--aug-scale-max", &a.scale_max, "max zoom"},
       {"--aug-rotate-deg", &a.rotate_deg, "max rotation [deg]"},
       {"--aug-brightness", &a.brightness, "max brightness shift [0,1 units]"},
       {"--aug-contrast", &a.contrast, "contrast factor range 1 +- c"},
       {"--aug-hue-deg", &a.hue_deg, "max hue shift [deg]"},
       {"--aug-gamma-min", &a.gamma_min, "min gamma"},
       {"--aug-gamma-max", &a.gamma_max, "max gamma"},
       {"--aug-blur-p", &a.blur_p, "Gaussian blur probability"},
       {"--aug-blur-sigma", &a.blur_sigma_max_px, "max blur sigma [px]"},
       {"--aug-noise", &a.noise_sigma_max, "max noise std [0,1 units]"},
       {"--crop-tip-p", &a.crop_tip_p, "probability that a crop contains a tip pixel"},
       {"--aug-channel-gain", &a.channel_gain,
        "per-channel gain range 1 +- g (white balance), 0 = off"},
       {"--aug-blood-p", &a.blood_p, "blood tint probability"},
       {"--aug-blood-max", &a.blood_max, "max blood tint (green/blue scaled by 1 - s)"},
       {"--aug-haze-p", &a.haze_p, "smoke/haze probability"},
       {"--aug-haze-max", &a.haze_max, "max haze opacity"},
       {"--aug-specular-p", &a.specular_p, "specular highlight probability"},
       {"--aug-motion-blur-p", &a.motion_blur_p, "motion blur probability"},
       {"--aug-motion-blur-px", &a.motion_blur_max_px, "max motion blur length [px]"},
       {"--aug-field-stop-p", &a.field_stop_p,
        "probability of a random circular field stop (mask cleared outside)"},
       {"--aug-recolour-p", &a.recolour_p,
        "probability that the instrument pixels get their own grey/gain/offset"},
       {"--aug-recolour-gain", &a.recolour_gain, "max instrument gain factor (and 1/g)"},
       {"--aug-recolour-offset", &a.recolour_offset, "max |instrument offset| [0,1 units]"},
       {"--aug-jpeg-p", &a.jpeg_p, "JPEG round-trip probability"},
       {"--aug-paste-p", &a.paste_p,
        "copy-paste probability: instruments of other images (--paste-sources) pasted"},
       {"--aug-paste-scale-min", &a.paste_scale_min, "min zoom of a pasted instrument"},
       {"--aug-paste-scale-max", &a.paste_scale_max, "max zoom of a pasted instrument"},
       {"--aug-paste-rotate-deg", &a.paste_rotate_deg, "max rotation of a pasted instrument [deg]"},
       {"--crop-height", &a.crop_height,
        "train on crops of this height [px] (0 = whole input); inference uses whole frames"},
       {"--crop-width", &a.crop_width, "train on crops of this width [px]"},
       {"--aug-specular-max", &a.specular_max, "max highlights per image"},
       {"--aug-jpeg-quality-min", &a.jpeg_quality_min, "min JPEG quality (max 95)"},
       {"--aug-paste-max", &a.paste_max, "max instruments pasted per image"}});
}

// The training and validation images and a description of where they came from.
struct Split {
  std::vector<ld::SegmentationSample> train, val;
  std::string description;
};

Split load_split(const Options& o) {
  if (o.holdout_gap > 0 && o.holdout_last <= 0)
    throw std::invalid_argument("--holdout-gap needs --holdout-last");
  Split s;
  const std::string& data_dir = o.data_dir;
  if (fs::is_directory(fs::path(data_dir) / "train")) {
    if (o.holdout_last > 0)
      throw std::invalid_argument("--holdout-last applies to a single set; " + data_dir +
                                  " has train/ and val/");
    s.train = ld::SegmentationFolder((fs::path(data_dir) / "train").string()).load_all();
    s.val = ld::SegmentationFolder((fs::path(data_dir) / "val").string()).load_all();
    s.description = data_dir + " (train/, val/)";
  } else {
    if (o.holdout_last <= 0)
      throw std::invalid_argument(data_dir +
                                  " has no train/ folder: pass --holdout-last N to split it");
    std::vector<ld::SegmentationSample> all = ld::SegmentationFolder(data_dir).load_all();
    if (static_cast<int>(all.size()) <= o.holdout_last)
      throw std::invalid_argument(data_dir + ": --holdout-last " + std::to_string(o.holdout_last) +
                                  " leaves no training image (" + std::to_string(all.size()) +
                                  " in total)");
    if (static_cast<int>(all.size()) <= o.holdout_last + o.holdout_gap)
      throw std::invalid_argument(data_dir + ": --holdout-gap " + std::to_string(o.holdout_gap) +
                                  " leaves no training image");
    s.val.assign(all.end() - o.holdout_last, all.end());
    s.train.assign(all.begin(), all.end() - o.holdout_last - o.holdout_gap);
    s.description = data_dir + " (train: first " + std::to_string(s.train.size()) +
                    ", held out: last " + std::to_string(o.holdout_last) +
                    (o.holdout_gap ? ", gap " + std::to_string(o.holdout_gap) : "") + ")";
  }
  if (o.max_train > 0 && static_cast<int>(s.train.size()) > o.max_train) {
    s.train.resize(o.max_train);
    s.description += ", first " + std::to_string(o.max_train) + " training images";
  }
  return s;
}

void write_summary(const lp::SegTrainResult& r, const std::string& description,
                   const fs::path& out) {
  nlohmann::json s = {{"complete", r.complete},
                      {"stopped_early", r.stopped_early},
                      {"resumed", r.resumed},
                      {"epochs_done", r.history.size()},
                      {"best_epoch", r.best_epoch},
                      {"best_val_iou", r.best_val_iou},
                      {"train_time_s", r.train_time_s},
                      {"model", r.model_path},
                      {"data", description}};
  std::ofstream(out / "train_summary.json") << s.dump(2) << "\n";
}

int run(const Options& opt) {
  lp::SegTrainOptions o = opt.train;
  o.distributed.read_environment(std::getenv);
  o.validate();
  const bool main = o.distributed.is_main();  // the other ranks write and print nothing
  // Augmentation runs in this thread between steps; OpenCV's own pool would only compete with
  // LibTorch's for the same cores.
  if (o.threads > 0) cv::setNumThreads(o.threads);
  const Split split = load_split(opt);
  o.data_description = split.description;
  std::vector<ld::SegmentationSample> paste;
  if (!opt.paste_dir.empty()) {
    const fs::path p = fs::is_directory(fs::path(opt.paste_dir) / "train")
                           ? fs::path(opt.paste_dir) / "train"
                           : fs::path(opt.paste_dir);
    paste = ld::SegmentationFolder(p.string()).load_all();
    paste.erase(std::remove_if(
                    paste.begin(), paste.end(),
                    [](const ld::SegmentationSample& s) { return cv::countNonZero(s.mask) == 0; }),
                paste.end());
    if (paste.empty())
      throw std::invalid_argument(opt.paste_dir + ": --paste-sources has no instrument to paste");
    o.data_description += "; pasted instruments from " + p.string() + " (" +
                          std::to_string(paste.size()) + " images)";
  }
  if (main)
    std::cerr << "train_seg: " << split.train.size() << " training, " << split.val.size()
              << " validation images from " << split.description << "\n";
  const fs::path out(opt.out_dir);
  if (main) fs::create_directories(out);
  const lp::SegTrainResult r = lp::train_segmentation(
      o, split.train, split.val, opt.out_dir, std::cerr,
      [&](const std::vector<lp::SegEpochRecord>& h) {
        if (main) write_curves(h, out);
      },
      paste);
  if (!main) return 0;
  if (!r.history.empty()) write_curves(r.history, out);
  write_summary(r, split.description, out);
  std::cerr << "train_seg: " << (r.complete ? "done" : "stopped") << ", best val IoU "
            << r.best_val_iou << " at epoch " << r.best_epoch << ", training time "
            << r.train_time_s << " s -> " << r.model_path << "\n";
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  add_training_options(app, o);
  add_augment_options(app, o.train);
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead,
                          {"--data", "--init-model", "--paste-sources"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

}  // namespace

int main(int argc, char** argv) {
  lapfov::app::ignore_broken_pipes();  // a dead peer rank: Gloo's error, not SIGPIPE
  return lapfov::app::tool_main<Options>(argc, argv, {"train_seg", kAbout}, add_options, run);
}
