#pragma once
// Training loop for the tip segmenter (paper §III-A: Adam, lr 1e-3, betas 0.9/0.999, batch 2,
// 50 epochs), free of LibTorch in its interface so the thin executables compile fast.
//
// Everything a run produces lives in `out_dir`:
//   checkpoint/             lapfov::perception::Checkpoint (every N batches + epoch end)
//   model.pt + model.json   best-so-far model (validation IoU; or the last, keep_best = false),
//                           exported TorchScript + model card
// Calling train_segmentation() again with the same options and out_dir resumes from the last
// checkpoint, mid-epoch included, and reproduces the uninterrupted run: the sample order of an
// epoch and each sample's augmentation are drawn from seeds derived from (seed, epoch, index),
// not from a generator whose state would have to be saved. A checkpoint of other options is
// refused (the error names the field); device, threads, checkpoint_every_batches and epochs may
// differ (a larger `epochs` trains on as one longer run would).
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "lapfov/data/segmentation_folder.hpp"
#include "lapfov/perception/augment.hpp"
#include "lapfov/perception/distributed.hpp"

namespace lapfov::perception {

struct SegTrainOptions {
  // Architecture (UNet11Options); replaced by the init model's card when init_model is set.
  double width_mult = 1.0;
  bool batch_norm = false;
  // Network input [px]; training samples are resized/cropped to it, inference resizes to it.
  int input_height = 256, input_width = 320;
  int epochs = 50, batch_size = 2;
  double lr = 1e-3, beta1 = 0.9, beta2 = 0.999, weight_decay = 0.0;
  double w_ce = 0.1, w_lovasz = 0.1, w_gdl = 0.8;
  std::uint64_t seed = 0;
  std::string device = "cpu";
  int threads = 0;  ///< torch intra-op threads, 0 = leave LibTorch's default
  int checkpoint_every_batches = 25;
  /// true: continue from a checkpoint in out_dir (refused if its configuration differs).
  /// false: delete it and start over.
  bool resume = true;
  /// true: out_dir/model.pt is the epoch with the best validation IoU. false: the last epoch
  /// (when the validation frames are also the test frames, so they must not pick the model).
  bool keep_best = true;
  std::string init_model;        ///< TorchScript file (with card) to start from: fine-tuning
  std::string data_description;  ///< recorded in the model card
  AugmentOptions augment;
  /// Test/ops hook: stop after this many optimizer steps in this call (after checkpointing),
  /// as if the process had been killed. 0 = run to the end.
  int stop_after_batches = 0;

  /// Data-parallel training (torchrun's variables): each of world_size ranks trains on its share
  /// of every step's batch_size * world_size images (batch_size is per rank), and only rank 0
  /// writes into out_dir. world_size 1 = one process.
  DistributedOptions distributed;

  void validate() const;  ///< throws std::invalid_argument naming the field
};

struct SegEpochRecord {
  int epoch = 0;  ///< 1-based
  double train_loss = 0, train_ce = 0, train_lovasz = 0, train_gdl = 0;
  double val_loss = 0, val_iou = 0, val_dice = 0, val_itpa = 0;
  double epoch_time_s = 0;
};

struct SegTrainResult {
  std::vector<SegEpochRecord> history;
  int best_epoch = 0;
  double best_val_iou = -1;
  double train_time_s = 0;  ///< summed over all calls of a resumed run
  bool resumed = false, complete = false, stopped_early = false;
  std::string model_path;  ///< out_dir/model.pt (best by validation IoU)
};

/// Data-parallel (opt.distributed.world_size > 1): every rank calls this with the same options and
/// samples; step b trains on images [b G, (b + 1) G) of the epoch's order (G = batch_size *
/// world_size), rank r on its rank_share of them, with the summed gradient of the ranks' shares
/// of the loss: for the cross entropy (a mean over equal-sized images) exactly the one-process
/// gradient with batch G; the Lovasz and generalized Dice terms are not means of per-image terms
/// and are computed per rank. Every rank validates (the same weights, the same result); rank 0
/// alone writes checkpoints and the export; resuming needs out_dir to be one shared folder.
///
/// Trains on `train`, validates on `val` each epoch. `on_epoch` (optional) is called after every
/// epoch with the history so far (e.g. to rewrite the curve CSV/PNG). Progress lines (rate, ETA)
/// go to `log`. `paste_sources` (optional): the instruments copy-paste compositing pastes
/// (augment.paste_p), e.g. rendered phantom instruments with exact masks; empty = the training
/// images themselves. Throws std::invalid_argument for bad options/data, std::runtime_error for IO.
SegTrainResult train_segmentation(
    const SegTrainOptions& opt, const std::vector<data::SegmentationSample>& train,
    const std::vector<data::SegmentationSample>& val, const std::string& out_dir, std::ostream& log,
    const std::function<void(const std::vector<SegEpochRecord>&)>& on_epoch = {},
    const std::vector<data::SegmentationSample>& paste_sources = {});

}  // namespace lapfov::perception
