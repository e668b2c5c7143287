#pragma once
// RoboDepth training (paper §II-A.2, SPEC §7): self-supervised depth whose metric scale comes from
// the robot's camera poses T_base_cam = T_base_ee * T_ee_cam. Every hierarchical pair (m, n) is
// warped both ways with one network (Siamese, shared weights) and
//   L = sum_s mu * L_re^s + lambda * L_s^s,  s in {1, 1/2, 1/4, 1/8}   (Eq. (5))
// Frames are streamed from the HDF5 files pair by pair; nothing is loaded whole.
// No LibTorch in this header: the tools only see options and results.
//
//   lapfov::perception::RoboDepthTrainOptions opt;      // paper defaults
//   opt.validate();
//   auto res = lapfov::perception::train_robodepth(opt, {"train.h5"}, {"val.h5"}, "out/",
//   std::cout);
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lapfov/data/pair_sampler.hpp"
#include "lapfov/perception/depth_net_options.hpp"
#include "lapfov/perception/distributed.hpp"

namespace lapfov::perception {

struct RoboDepthLossOptions {
  double alpha = 0.85;  ///< SSIM weight of Eq. (4)
  double mu = 0.8;      ///< reconstruction weight of Eq. (5)
  double lambda = 0.2;  ///< smoothness weight of Eq. (5)
  int num_scales = 4;   ///< {1, 1/2, 1/4, 1/8}
  /// Which map the edge-aware smoothness acts on: "depth" (the paper: D_k in metres) or
  /// "norm_disp" (monodepth2: disparity divided by its mean).
  std::string smoothness_on = "depth";
  /// Photometric alignment of each warped source before Eq. (4): "none" (the paper) or "gain"
  /// (one exposure factor per view pair, mean target / mean warped source over the valid pixels,
  /// not differentiated). The light rides on the scope, so a point's brightness changes with
  /// the camera's distance to it; the gain takes out the common part of that change.
  std::string brightness = "none";
  /// Extra Eq. (4) weight on the instrument (beyond the paper; 0 = off): target pixels within
  /// tool_dilate_px (network resolution) of the sequence's tool_mask count 1 + tool_weight times
  /// in L_re. The controller reads the instrument's depth, yet it is ~4 % of the pixels; its
  /// silhouette edges are where the warp is most sensitive to its depth. Needs /tool_mask.
  double tool_weight = 0.0;
  int tool_dilate_px = 2;
  void validate() const;
};

struct RoboDepthTrainOptions {
  DepthNetOptions net;
  RoboDepthLossOptions loss;
  int height = 256, width = 320;  ///< network input size [px], multiples of 32, at least 64
  int epochs = 30;
  int batch_size = 12;  ///< images per step; each pair gives 2 (both directions)
  double learning_rate = 1e-4;
  int lr_step_epochs = 15;  ///< multiply lr by lr_gamma every this many epochs (0 = never)
  double lr_gamma = 0.1;
  int max_pairs_per_epoch = 0;  ///< 0 = every pair of S each epoch; else a random subset
  int max_level = -1;           ///< keep pair levels l <= this (-1 = all)
  int min_level = 0;            ///< keep pair levels l >= this
  /// How an epoch's subset of S is drawn when max_pairs_per_epoch < |S|: "uniform" (every pair
  /// equally likely) or "level" (every level equally represented, data::level_balanced_subset).
  /// Level balancing and the augmentation below were worse on held-out phantom placements
  /// (docs/experiments.md, 2026-12-13); they stay off by default.
  std::string pair_sampling = "uniform";
  /// Augmentation (0 = off, the paper): the share of pairs mirrored left-right (images, image
  /// circle, intrinsics and relative pose together: mirror_intrinsics, mirror_pose), and the
  /// strength of jitter_colours on the network's input.
  double hflip_p = 0.0;
  double color_jitter = 0.0;
  unsigned seed = 1;
  int num_threads = 0;  ///< torch intra-op threads, 0 = leave as is
  int val_every_epochs = 1;
  /// Export the weights of the epoch with the lowest validation tip AbsRel (kept in best.pt)
  /// instead of the last epoch's. A resumed run keeps the best of all its validated epochs;
  /// with no validated epoch at all the last epoch is exported.
  bool export_best_val = true;
  int val_max_frames = 200;  ///< frames of the validation files used per evaluation
  /// Multiplies every translation (T_base_ee and T_ee_cam) before training: the scale experiment.
  double translation_scale = 1.0;
  /// Frames whose poses violate these are refused (see validate_training_sequence).
  double max_plausible_translation_m = 3.0;
  double min_baseline_m = 1e-4;
  double grad_clip_norm = 0.0;  ///< 0 = off
  /// Exponential moving average of the weights (and BatchNorm statistics) after every step, with
  /// this decay (0 = off). When on, validation, best.pt and the export use the averaged weights.
  double ema_decay = 0.0;
  /// BatchNorm normalises with its running statistics, never updated (a per-sample affine map),
  /// instead of each batch's. With several ranks, batch statistics are each rank's own batch's
  /// (no SyncBatchNorm), so only a frozen BatchNorm trains exactly as one process with the global
  /// batch does.
  bool freeze_batch_norm = false;
  /// true: continue from the checkpoint in out_dir/checkpoint after its last finished epoch
  /// (refused if its configuration differs). false: delete it and start over.
  bool resume = true;
  /// Data-parallel training (torchrun's variables): each of world_size ranks trains on its share
  /// of every step's batch_size * world_size pairs (batch_size is per rank), and only rank 0
  /// writes into out_dir. world_size 1 = one process.
  DistributedOptions distributed;
  void validate() const;
};

/// Throws lapfov::data::DataError (naming `where`) for a sequence that cannot teach metric
/// depth: fewer than 2 frames, no camera baseline (all poses identical), translations that look
/// like millimetres, a non-rigid T_ee_cam.
void validate_training_sequence(const std::string& where,
                                const std::vector<Eigen::Matrix4d>& T_base_ee,
                                const Eigen::Matrix4d& T_ee_cam,
                                const RoboDepthTrainOptions& options);

/// A pair after level filtering, with its file and sequence.
struct TrainingPair {
  int file = 0;
  std::string sequence;
  lapfov::data::FramePair pair;
};

struct RoboDepthTrainResult {
  int epochs_run = 0;
  long steps = 0;
  double train_seconds = 0.0;
  double final_loss = 0.0;
  double val_tip_abs_rel = -1.0;  ///< last validation tip-depth AbsRel (-1 = no validation)
  double val_dense_abs_rel = -1.0;
  int exported_epoch = 0;                  ///< the epoch whose weights were exported
  double exported_val_tip_abs_rel = -1.0;  ///< its validation tip AbsRel (-1 = no validation)
  int num_pairs = 0;                       ///< |S| over all training sequences
  std::string model_path;                  ///< exported TorchScript
};

/// Training history: train rows (epoch, step, loss, reconstruction, smoothness, lr, elapsed_s),
/// averaged over 20 steps; val rows (epoch, step, val_tip_abs_rel, val_dense_abs_rel).
struct RoboDepthCurves {
  std::vector<std::vector<double>> train, val;
};

/// Trains, writes into out_dir: curves.csv, val_curves.csv, checkpoint/ (lapfov::perception::
/// Checkpoint, after every epoch), best.pt (the best validated epoch's weights), robodepth.pt
/// (TorchScript, metric depth) and robodepth.json (model card). `log` gets progress lines with
/// rate and ETA; `on_epoch` (optional) sees the curves after every epoch (the tool plots them).
///
/// Data-parallel (options.distributed.world_size > 1): every rank calls this with the same
/// options and files; step k trains on pairs [k G, (k + 1) G) of the epoch's order (G = batch_size
/// * world_size), rank r on its rank_share of them, and the gradients are those of the whole G
/// pairs (the reconstruction term normalised by the valid pixels of all ranks), so the run
/// trains as one process with batch_size G would. Mirroring and colour jitter are drawn per pair
/// from (seed, epoch, pair). Rank 0 alone writes out_dir; resuming needs out_dir to be the same
/// folder (a shared file system) on every rank, and the same world size.
///
/// A resumed run continues after the checkpoint's last finished epoch and trains the epochs
/// after it exactly as the uninterrupted run would (weights, optimizer, EMA, sample order and
/// LibTorch's generator are restored). Options that change the weights, and the training files,
/// must match the checkpoint's (the error names the field); threads, validation and export
/// settings may differ, and a larger `epochs` trains on as one longer run would.
RoboDepthTrainResult train_robodepth(
    const RoboDepthTrainOptions& options, const std::vector<std::string>& train_files,
    const std::vector<std::string>& val_files, const std::string& out_dir, std::ostream& log,
    const std::function<void(const RoboDepthCurves&)>& on_epoch = {});

}  // namespace lapfov::perception
