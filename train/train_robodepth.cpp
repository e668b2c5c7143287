// train_robodepth: self-supervised, scale-aware monocular depth from pose-logged sequences
// (RoboDepth, paper §II-A.2, SPEC §7). The metric scale comes from the logged robot poses
// T_base_cam = T_base_ee * T_ee_cam; no depth labels are used for training (only for the optional
// validation curve). Rerunning the same command continues from OUT/checkpoint/ after its last
// finished epoch (--no-resume starts over).
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/plot.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/perception/robodepth_train.hpp"

namespace lp = lapfov::perception;

namespace {

constexpr char kAbout[] =
    R"(Train RoboDepth (paper Sec. II-A.2): a disparity network whose metric scale comes from the
robot's camera poses, with hierarchical pairs, SSIM+L1 warping loss over 4 scales and
edge-aware smoothness. SEQS are lapfov.sequence/1 HDF5 files (streamed frame by frame).
Writes OUT/robodepth.pt (TorchScript: raw RGB [B,3,H,W] in [0,1] -> depth [B,1,H,W] in m),
OUT/robodepth.json (model card), curves.csv/val_curves.csv/curves.png, best.pt and
OUT/checkpoint/. Rerunning the same command resumes. Data-parallel: launch N copies with
torchrun's variables (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT); see docs/training.md.
Profiles: configs/robodepth_paper.yaml, configs/robodepth_cpu.yaml.)";

struct Options {
  std::vector<std::string> data, val;
  std::string out;
  lp::RoboDepthTrainOptions train;
};

void add_training_options(CLI::App& app, Options& opt) {
  lp::RoboDepthTrainOptions& o = opt.train;
  app.add_option("--data", opt.data, "training sequence file(s) (HDF5)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--val", opt.val,
                 "validation sequence file(s) with GT depth + tip masks (curves only)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", opt.out, "output folder")->required();
  lapfov::app::add_option_rows(
      app,
      {{"--width-mult", &o.net.width_mult, "encoder/decoder channel multiplier (1 = ResNet-18)"},
       {"--min-depth", &o.net.min_depth_m, "Dmin of Eq. (1) [m]"},
       {"--max-depth", &o.net.max_depth_m, "Dmax of Eq. (1) [m]"},
       {"--init-depth", &o.net.init_depth_m,
        "depth the untrained net starts at [m] (disparity-head bias; 0 = bias 0)"}});
  // --height/--width: the former names of --input-height/--input-width (train_seg's).
  lapfov::app::add_option_rows(
      app,
      {{"--input-height,--height", &o.height,
        "network input height [px], multiple of 32, at least 64"},
       {"--input-width,--width", &o.width, "network input width [px], multiple of 32, at least 64"},
       {"--epochs", &o.epochs, "epochs"},
       {"--batch-size", &o.batch_size, "pairs per step (each gives 2 target views)"},
       {"--lr", &o.learning_rate, "Adam learning rate (betas 0.9, 0.999)"},
       {"--lr-step-epochs", &o.lr_step_epochs, "decay lr by --lr-gamma every N epochs (0 = never)"},
       {"--lr-gamma", &o.lr_gamma, "lr decay factor"},
       {"--max-pairs-per-epoch", &o.max_pairs_per_epoch,
        "random subset of the pairs per epoch (0 = all of S)"},
       {"--min-level", &o.min_level, "smallest pair level l (baseline 2^l frames)"},
       {"--max-level", &o.max_level, "largest pair level l (-1 = all)"}});
  app.add_option("--pair-sampling", o.pair_sampling,
                 "how an epoch's subset of S is drawn (with --max-pairs-per-epoch): uniform | "
                 "level (an equal share per level, so long baselines are not diluted)")
      ->check(CLI::IsMember({"uniform", "level"}));
}

void add_loss_options(CLI::App& app, lp::RoboDepthTrainOptions& o) {
  lapfov::app::add_option_rows(
      app, {{"--alpha", &o.loss.alpha, "SSIM weight of Eq. (4)"},
            {"--mu", &o.loss.mu, "reconstruction weight of Eq. (5)"},
            {"--lambda", &o.loss.lambda, "smoothness weight of Eq. (5)"},
            {"--num-scales", &o.loss.num_scales, "loss scales (4 = {1,1/2,1/4,1/8})"},
            {"--smoothness-on", &o.loss.smoothness_on,
             "map the smoothness acts on: depth (paper, metres) | norm_disp (monodepth2)"}});
  app.add_option("--brightness", o.loss.brightness,
                 "align the warped source's exposure before Eq. (4): none (paper) | gain (one "
                 "factor per pair, for a light that moves with the scope)")
      ->check(CLI::IsMember({"none", "gain"}));
  app.add_option("--tool-weight", o.loss.tool_weight,
                 "extra Eq. (4) weight on pixels near the instrument: they count 1 + W times "
                 "(needs /tool_mask in the training files; 0 = off, the paper)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--tool-dilate-px", o.loss.tool_dilate_px,
                 "with --tool-weight: grow the tool mask by this many pixels at network "
                 "resolution, so both sides of its silhouette count")
      ->check(CLI::Range(0, 16));
  // --hflip: the former name of --aug-hflip (train_seg's).
  app.add_option("--aug-hflip,--hflip", o.hflip_p,
                 "share of pairs mirrored left-right, poses and intrinsics with them (0 = off)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--color-jitter", o.color_jitter,
                 "brightness/contrast/saturation jitter of the network input, factors in "
                 "[1-x, 1+x] (0 = off)")
      ->check(CLI::Range(0.0, 0.99));
  app.add_option("--translation-scale", o.translation_scale,
                 "multiply every logged translation (scale experiment; 1 = as logged)");
  app.add_option("--max-plausible-translation", o.max_plausible_translation_m,
                 "refuse poses with larger translations [m] (catches millimetres)");
}

void add_run_options(CLI::App& app, lp::RoboDepthTrainOptions& o) {
  app.add_option("--ema-decay", o.ema_decay,
                 "exponential moving average of the weights, validated and exported (0 = off)")
      ->check(CLI::Range(0.0, 0.9999));
  lapfov::app::add_option_rows(
      app, {{"--grad-clip", &o.grad_clip_norm, "gradient norm clip (0 = off)"},
            {"--freeze-batch-norm,!--no-freeze-batch-norm", &o.freeze_batch_norm,
             "BatchNorm uses its running statistics, not the batch's (data-parallel: exact "
             "equivalence with one process)"},
            {"--val-every", &o.val_every_epochs, "validate every N epochs"},
            {"--val-max-frames", &o.val_max_frames, "validation frames per evaluation"}});
  auto* keep = app.add_flag("--keep-best,!--keep-last", o.export_best_val,
                            "export the epoch with the lowest validation tip AbsRel (default; the "
                            "last without --val) or the last epoch");
  // --export best|last: the former form of --keep-best/--keep-last (train_seg's).
  app.add_option_function<std::string>(
         "--export", [&o](const std::string& v) { o.export_best_val = v == "best"; },
         "best | last: same as --keep-best | --keep-last")
      ->check(CLI::IsMember({"best", "last"}))
      ->excludes(keep);
  app.add_option("--seed", o.seed, "random seed");
  app.add_option("--dist-timeout", o.distributed.timeout_s,
                 "data-parallel: give up on a collective (a dead or hung rank) after this [s]")
      ->check(CLI::PositiveNumber);
  lapfov::app::add_compute_options(app, o.num_threads);
  lapfov::app::add_resume_flag(app, o.resume);
}

// OUT/curves.png: the training loss and, with --val, the validation AbsRel.
void plot_curves(const lp::RoboDepthCurves& c, const std::string& out) {
  lapfov::app::Figure fig;
  fig.title = "train_robodepth: " + out;
  fig.xlabel = "step";
  lapfov::app::Series loss{"train loss (Eq. 5)", {}, {}, 0x1f77b4},
      re{"reconstruction", {}, {}, 0xff7f0e, true};
  for (const auto& r : c.train) {
    loss.x.push_back(r[1]);
    loss.y.push_back(r[2]);
    re.x.push_back(r[1]);
    re.y.push_back(r[3]);
  }
  fig.panels.push_back({"loss", {loss, re}, true});
  if (!c.val.empty()) {
    lapfov::app::Series tip{"val tip AbsRel", {}, {}, 0xd62728},
        dense{"val dense AbsRel", {}, {}, 0x2ca02c};
    for (const auto& r : c.val) {
      tip.x.push_back(r[1]);
      tip.y.push_back(r[2]);
      dense.x.push_back(r[1]);
      dense.y.push_back(r[3]);
    }
    fig.panels.push_back({"validation AbsRel", {tip, dense}});
  }
  if (!c.train.empty()) lapfov::app::save_plot(fig, out + "/curves.png");
}

int run(const Options& opt) {
  lp::RoboDepthTrainOptions o = opt.train;
  o.distributed.read_environment(std::getenv);
  o.validate();
  const bool main = o.distributed.is_main();
  const auto res = lp::train_robodepth(o, opt.data, opt.val, opt.out, std::cout,
                                       [&](const lp::RoboDepthCurves& c) {
                                         if (main) plot_curves(c, opt.out);
                                       });
  if (!main) return 0;
  std::cout << "train_robodepth: " << res.epochs_run << " epochs, " << res.steps << " steps in "
            << res.train_seconds << " s; final loss " << res.final_loss;
  if (res.val_tip_abs_rel >= 0)
    std::cout << "; last val tip AbsRel " << 100.0 * res.val_tip_abs_rel << " %";
  if (res.exported_val_tip_abs_rel >= 0)
    std::cout << "; exported epoch " << res.exported_epoch << " (val tip AbsRel "
              << 100.0 * res.exported_val_tip_abs_rel << " %)";
  std::cout << "\nmodel: " << res.model_path << "\n";
  return 0;
}

void add_options(CLI::App& app, Options& o) {
  add_training_options(app, o);
  add_loss_options(app, o.train);
  add_run_options(app, o.train);
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--data", "--val"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

}  // namespace

int main(int argc, char** argv) {
  lapfov::app::ignore_broken_pipes();  // a dead peer rank: Gloo's error, not SIGPIPE
  return lapfov::app::tool_main<Options>(argc, argv, {"train_robodepth", kAbout}, add_options, run);
}
