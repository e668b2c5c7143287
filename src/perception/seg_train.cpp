#include "lapfov/perception/seg_train.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <ostream>
#include <random>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "lapfov/core/progress.hpp"
#include "lapfov/perception/checkpoint.hpp"
#include "lapfov/perception/distributed.hpp"
#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/seg_loss.hpp"
#include "lapfov/perception/seg_metrics.hpp"
#include "lapfov/perception/unet11.hpp"

namespace lapfov::perception {
namespace fs = std::filesystem;

// JSON forms (model card, checkpoint state): one key per field, named as the field.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(AugmentOptions, enabled, hflip_p, vflip_p, scale_min, scale_max,
                                   rotate_deg, brightness, contrast, hue_deg, gamma_min, gamma_max,
                                   blur_p, blur_sigma_max_px, noise_sigma_max, crop_height,
                                   crop_width, crop_tip_p, channel_gain, blood_p, blood_max, haze_p,
                                   haze_max, specular_p, specular_max, motion_blur_p,
                                   motion_blur_max_px, field_stop_p, recolour_p, recolour_gain,
                                   recolour_offset, jpeg_p, jpeg_quality_min, paste_p, paste_max,
                                   paste_scale_min, paste_scale_max, paste_rotate_deg)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SegEpochRecord, epoch, train_loss, train_ce, train_lovasz,
                                   train_gdl, val_loss, val_iou, val_dice, val_itpa, epoch_time_s)
using nlohmann::json;

void SegTrainOptions::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("train options: " + m); };
  if (!(width_mult > 0)) fail("width_mult must be > 0");
  if (input_height <= 0 || input_width <= 0 || input_height % 32 || input_width % 32)
    fail("input_height and input_width must be positive multiples of 32 (UNet11 pools 5x)");
  if (epochs < 1) fail("epochs must be >= 1");
  if (batch_size < 1) fail("batch_size must be >= 1");
  if (!(lr > 0)) fail("lr must be > 0");
  if (!(beta1 >= 0 && beta1 < 1 && beta2 >= 0 && beta2 < 1)) fail("betas must be in [0,1)");
  if (weight_decay < 0) fail("weight_decay must be >= 0");
  if (threads < 0) fail("threads must be >= 0");
  if (checkpoint_every_batches < 1) fail("checkpoint_every_batches must be >= 1");
  if (stop_after_batches < 0) fail("stop_after_batches must be >= 0");
  SegLossWeights{w_ce, w_lovasz, w_gdl}.validate();
  distributed.validate();
  augment.validate();
  if (augment.crop_height > 0 &&
      (augment.crop_height % 32 || augment.crop_width % 32 || augment.crop_height > input_height ||
       augment.crop_width > input_width))
    fail("crop size must be a multiple of 32 and fit inside the input size");
}

namespace {

std::vector<size_t> epoch_order(size_t n, std::uint64_t seed, int epoch) {
  std::vector<size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(sample_seed(seed, static_cast<std::uint64_t>(epoch), 0x5eedull));
  // Fisher-Yates with our own index draw: std::shuffle's use of the engine is unspecified.
  for (size_t i = n; i > 1; --i) std::swap(idx[i - 1], idx[rng() % i]);
  return idx;
}

// Everything that changes the result (not device/threads/checkpoint cadence), as recorded in
// the model card; checkpoint_config() is what a resumed run must share.
json config_json(const SegTrainOptions& o, const UNet11Options& arch) {
  json c = {{"width_mult", arch.width_mult()},
            {"batch_norm", arch.batch_norm()},
            {"input_height", o.input_height},
            {"input_width", o.input_width},
            {"epochs", o.epochs},
            {"batch_size", o.batch_size},
            {"lr", o.lr},
            {"betas", {o.beta1, o.beta2}},
            {"weight_decay", o.weight_decay},
            {"loss_weights", {{"ce", o.w_ce}, {"lovasz", o.w_lovasz}, {"gdl", o.w_gdl}}},
            {"seed", o.seed},
            {"keep_best", o.keep_best},
            {"init_model", o.init_model},
            {"data", o.data_description},
            {"augment", o.augment}};
  // Data-parallel: the global batch is batch_size * world_size images.
  if (o.distributed.world_size > 1) c["world_size"] = o.distributed.world_size;
  return c;
}

// The epochs already trained are a prefix of a longer run (nothing depends on the total), so a
// checkpoint may be continued with another `epochs`.
json checkpoint_config(json config) {
  config.erase("epochs");
  return config;
}

struct Batch {
  torch::Tensor images;  // [B,3,H,W] float [0,1]
  torch::Tensor masks;   // [B,H,W] int64
};

Batch make_batch(const std::vector<AugmentedSample>& s, const torch::Device& dev) {
  const int64_t B = s.size(), H = s[0].image.rows, W = s[0].image.cols;
  std::vector<torch::Tensor> img;
  torch::Tensor msk = torch::empty({B, H, W}, torch::kUInt8);
  for (int64_t b = 0; b < B; ++b) {
    CV_Assert(s[b].mask.isContinuous());
    img.push_back(float_rgb_to_tensor(s[b].image));
    std::memcpy(msk[b].data_ptr<uint8_t>(), s[b].mask.data, H * W);
  }
  return {torch::cat(img).to(dev), msk.to(torch::kLong).to(dev)};
}

struct RunState {
  int epoch = 0;       // 0-based epoch in progress
  int next_batch = 0;  // first batch of `epoch` not yet trained
  double sum_loss = 0, sum_ce = 0, sum_lovasz = 0, sum_gdl = 0;
  int sum_count = 0;
  double epoch_time_s = 0;  // time spent so far in `epoch`
  double elapsed_s = 0;
  int best_epoch = 0;
  double best_val_iou = -1;
  bool complete = false;  // epoch == epochs: not stored, a resumed run may train longer
  std::vector<SegEpochRecord> history;
};

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(RunState, epoch, next_batch, sum_loss, sum_ce, sum_lovasz,
                                   sum_gdl, sum_count, epoch_time_s, elapsed_s, best_epoch,
                                   best_val_iou, history)

// The architecture: the options', or the init model's (from its card) when fine-tuning, whose
// TorchScript module is loaded into `init`.
UNet11Options architecture(const SegTrainOptions& opt, torch::jit::Module& init,
                           std::ostream& log) {
  UNet11Options arch;
  arch.width_mult(opt.width_mult).batch_norm(opt.batch_norm);
  if (opt.init_model.empty()) return arch;
  ModelCard card;
  init = load_torchscript(opt.init_model, torch::kCPU, &card);
  const json extra = json::parse(card.extra_json);
  if (card.kind != "segmentation" || card.architecture != "unet11")
    throw std::invalid_argument(opt.init_model + ": not a UNet11 segmentation model");
  arch.width_mult(extra.at("arch").at("width_mult").get<double>())
      .batch_norm(extra.at("arch").at("batch_norm").get<bool>());
  log << "init: " << opt.init_model << " (width " << arch.width_mult() << ", batch norm "
      << (arch.batch_norm() ? "on" : "off") << ", from its card)\n";
  return arch;
}

// The network initialised from opt.seed, or with the init model's weights, on `device`.
UNet11 seeded_model(const SegTrainOptions& opt, const UNet11Options& arch,
                    const torch::jit::Module& init, const torch::Device& device) {
  torch::manual_seed(opt.seed);
  UNet11 model(arch);
  if (!opt.init_model.empty()) load_parameters_from(init, *model);
  model->to(device);
  return model;
}

size_t global_batch(const SegTrainOptions& o) {
  return static_cast<size_t>(o.batch_size) * static_cast<size_t>(o.distributed.world_size);
}

fs::path created_directory(const std::string& dir) {
  const fs::path p(dir);
  fs::create_directories(p);
  return p;
}

// One call of train_segmentation, built in place: its inputs, the model and optimizer, the
// checkpoint and the run's state (RunState, what the checkpoint keeps). The steps below
// (resume, epoch, validation, export, checkpoint) work on it.
struct SegRun {
  SegRun(const SegTrainOptions& options, const torch::Device& dev,
         const std::vector<data::SegmentationSample>& train_set,
         const std::vector<data::SegmentationSample>& val_set, const std::string& out_dir,
         std::ostream& os);
  SegRun(const SegRun&) = delete;
  SegRun& operator=(const SegRun&) = delete;

  double call_elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_call).count();
  }
  double epoch_elapsed() const {
    return epoch_time_before +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t_epoch).count();
  }

  const SegTrainOptions& opt;
  const torch::Device device;
  const std::vector<data::SegmentationSample>& train;
  const std::vector<data::SegmentationSample>& val;
  /// Instruments pasted by copy-paste compositing (augment.paste_p): the caller's extra sources,
  /// or the training set itself.
  const std::vector<data::SegmentationSample>* paste = nullptr;
  std::ostream& log;  ///< rank 0's log; the other ranks' is a null stream
  ProcessGroup pg;    ///< one process: an identity
  const bool main;    ///< rank 0: the one that writes out_dir
  const std::chrono::steady_clock::time_point t_call = std::chrono::steady_clock::now();
  torch::jit::Module init;  ///< the starting weights when fine-tuning
  const UNet11Options arch;
  const json config;
  UNet11 model;
  torch::optim::Adam optim;
  const fs::path out;
  const Checkpoint ckpt;
  const std::vector<CheckpointModule> ckpt_modules;
  const SegLossWeights lw;
  const int n_batches;  ///< optimizer steps per epoch, each over batch_size * world_size images
  RunState st;
  SegTrainResult res;
  double elapsed_before = 0;            ///< training time of the earlier calls
  std::vector<AugmentedSample> val_in;  ///< validation inputs: resized once, no augmentation
  int steps_this_call = 0;
  std::chrono::steady_clock::time_point t_epoch;  ///< when this call began the epoch
  double epoch_time_before = 0;                   ///< time spent in the epoch before that
};

SegRun::SegRun(const SegTrainOptions& options, const torch::Device& dev,
               const std::vector<data::SegmentationSample>& train_set,
               const std::vector<data::SegmentationSample>& val_set, const std::string& out_dir,
               std::ostream& os)
    : opt(options),
      device(dev),
      train(train_set),
      val(val_set),
      log(os),
      pg(options.distributed),
      main(pg.is_main()),
      arch(architecture(opt, init, os)),
      config(config_json(opt, arch)),
      model(seeded_model(opt, arch, init, dev)),
      optim(model->parameters(), torch::optim::AdamOptions(opt.lr)
                                     .betas({opt.beta1, opt.beta2})
                                     .weight_decay(opt.weight_decay)),
      out(main ? created_directory(out_dir) : fs::path(out_dir)),
      ckpt((out / "checkpoint").string()),
      ckpt_modules{{"model", model.get()}},
      lw{opt.w_ce, opt.w_lovasz, opt.w_gdl},
      n_batches(static_cast<int>((train.size() + global_batch(opt) - 1) / global_batch(opt))) {}

// A fresh start deletes the checkpoint; otherwise the run continues from it, mid-epoch included.
void resume_or_restart(SegRun& r) {
  if (!r.opt.resume && r.main) r.ckpt.remove();
  r.pg.check_same(0, "the start");  // no rank looks for the checkpoint before rank 0 removed it
  if (r.ckpt.exists()) {
    r.st = r.ckpt.load(checkpoint_config(r.config), r.ckpt_modules, r.optim).get<RunState>();
    r.st.complete = r.st.epoch >= r.opt.epochs;
    r.res.resumed = true;
    r.log << "resuming " << r.out.string() << " at epoch " << r.st.epoch + 1 << ", batch "
          << r.st.next_batch << (r.st.complete ? " (training already complete)" : "") << "\n";
  }
  r.elapsed_before = r.st.elapsed_s;
  // The same starting point on every rank: the same checkpoint resumed, rank 0's weights.
  const std::string shared = " to resume from (OUT must be one shared folder for all ranks)";
  r.pg.check_same(r.st.epoch, "the epoch" + shared);
  r.pg.check_same(r.st.next_batch, "the batch" + shared);
  r.pg.broadcast_module(*r.model);
}

void save_checkpoint(SegRun& r) {
  r.st.elapsed_s = r.elapsed_before + r.call_elapsed();
  if (r.main) r.ckpt.save(checkpoint_config(r.config), json(r.st), r.ckpt_modules, r.optim);
}

void fill_result(SegRun& r) {
  r.res.history = r.st.history;
  r.res.best_epoch = r.st.best_epoch;
  r.res.best_val_iou = r.st.best_val_iou;
  r.res.train_time_s = r.st.elapsed_s;
  r.res.complete = r.st.complete;
  r.res.model_path = (r.out / "model.pt").string();
}

std::vector<AugmentedSample> validation_inputs(const SegRun& r) {
  AugmentOptions no_aug;
  no_aug.enabled = false;
  std::vector<AugmentedSample> in;
  std::mt19937_64 unused(0);
  for (const auto& s : r.val)
    in.push_back(
        augment_sample(s.image, s.mask, r.opt.input_height, r.opt.input_width, no_aug, unused));
  return in;
}

// Training sample `i` of epoch `epoch`, augmented from (seed, epoch, i): with probability paste_p
// it first gets 1..paste_max instruments of other images pasted (a stream of its own, so that
// turning compositing on leaves every other draw as it was).
AugmentedSample training_sample(const SegRun& r, size_t i, int epoch) {
  const auto& opt = r.opt;
  const auto& s = r.train[i];
  std::mt19937_64 rng(sample_seed(opt.seed, static_cast<std::uint64_t>(epoch) + 1, i));
  const auto& pool = *r.paste;
  const bool self = &pool == &r.train;
  if (opt.augment.paste_p > 0 && pool.size() > (self ? 1u : 0u)) {
    std::mt19937_64 prng(
        sample_seed(opt.seed ^ 0x7061737465ull, static_cast<std::uint64_t>(epoch) + 1, i));
    if (std::uniform_real_distribution<double>(0, 1)(prng) < opt.augment.paste_p) {
      cv::Mat img = s.image.clone(), mask = s.mask.clone();
      const int n =
          1 + static_cast<int>(prng() % static_cast<std::uint64_t>(opt.augment.paste_max));
      for (int k = 0; k < n; ++k) {
        size_t j = prng() % pool.size();
        if (self && j == i) j = (j + 1) % pool.size();
        paste_instrument(img, mask, pool[j].image, pool[j].mask, opt.augment, prng);
      }
      return augment_sample(img, mask, opt.input_height, opt.input_width, opt.augment, rng);
    }
  }
  return augment_sample(s.image, s.mask, opt.input_height, opt.input_width, opt.augment, rng);
}

// Global batch `b` of the epoch's `order` (batch_size * world_size images), of which this rank
// trains its rank_share, each sample augmented from (seed, epoch, index): one step. Each rank
// backpropagates its share of the global loss (its mean times its share of the images), and the
// summed gradients are the global batch's for the per-pixel-mean cross entropy; the Lovasz and
// Dice terms are computed per rank (each over its own images).
void train_batch(SegRun& r, const std::vector<size_t>& order, int b) {
  const auto& opt = r.opt;
  auto& st = r.st;
  const size_t g0 = static_cast<size_t>(b) * global_batch(opt),
               g1 = std::min(r.train.size(), g0 + global_batch(opt));
  const Share mine = rank_share(static_cast<int>(g1 - g0), r.pg.rank(), r.pg.world_size());
  std::vector<AugmentedSample> batch;
  for (size_t k = g0 + mine.begin; k < g0 + mine.end; ++k)
    batch.push_back(training_sample(r, order[k], st.epoch));
  const double share = static_cast<double>(batch.size()) / static_cast<double>(g1 - g0);
  std::vector<double> parts{0, 0, 0, 0};  // this rank's shares of loss, ce, lovasz, gdl
  r.optim.zero_grad();
  if (!batch.empty()) {
    const Batch x = make_batch(batch, r.device);
    const SegLossTerms loss = seg_loss(r.model->forward(x.images), x.masks, r.lw);
    (r.pg.world_size() == 1 ? loss.total : loss.total * share).backward();
    parts = {share * loss.total.item<double>(), share * loss.ce.item<double>(),
             share * loss.lovasz.item<double>(), share * loss.gdl.item<double>()};
  }
  r.pg.sum_gradients(*r.model);
  r.optim.step();
  parts = r.pg.sum(parts);
  const double l = parts[0];
  if (!std::isfinite(l))
    throw std::runtime_error("training diverged: non-finite loss at epoch " +
                             std::to_string(st.epoch + 1) + ", batch " + std::to_string(b));
  st.sum_loss += l;
  st.sum_ce += parts[1];
  st.sum_lovasz += parts[2];
  st.sum_gdl += parts[3];
  st.sum_count += 1;
  st.next_batch = b + 1;
  ++r.steps_this_call;
}

// The rest of epoch st.epoch, checkpointing every checkpoint_every_batches; false when
// stop_after_batches ended the call (after a checkpoint).
bool train_epoch(SegRun& r, core::Progress& prog) {
  const auto& opt = r.opt;
  auto& st = r.st;
  r.t_epoch = std::chrono::steady_clock::now();
  r.epoch_time_before = st.epoch_time_s;
  const std::vector<size_t> order = epoch_order(r.train.size(), opt.seed, st.epoch);
  r.model->train();
  for (int b = st.next_batch; b < r.n_batches; ++b) {
    train_batch(r, order, b);
    char extra[96];
    std::snprintf(extra, sizeof extra, "epoch %d/%d loss %.4f", st.epoch + 1, opt.epochs,
                  st.sum_loss / st.sum_count);
    prog.advance(1, extra);
    const bool stop = opt.stop_after_batches > 0 && r.steps_this_call >= opt.stop_after_batches;
    if (st.next_batch % opt.checkpoint_every_batches == 0 || stop) {
      st.epoch_time_s = r.epoch_elapsed();
      save_checkpoint(r);
    }
    if (stop) {
      r.log << "stopping after " << r.steps_this_call << " batches (stop_after_batches)\n";
      r.res.stopped_early = true;
      fill_result(r);
      return false;
    }
  }
  return true;
}

// The epoch's record: its training losses, and the paper's Table I metrics on the validation
// split at the network input size.
SegEpochRecord validate_epoch(SegRun& r) {
  const auto& opt = r.opt;
  const auto& st = r.st;
  r.model->eval();
  SegEpochRecord rec;
  rec.epoch = st.epoch + 1;
  rec.train_loss = st.sum_loss / std::max(1, st.sum_count);
  rec.train_ce = st.sum_ce / std::max(1, st.sum_count);
  rec.train_lovasz = st.sum_lovasz / std::max(1, st.sum_count);
  rec.train_gdl = st.sum_gdl / std::max(1, st.sum_count);
  std::vector<SegImageMetrics> per_image;
  {
    torch::NoGradGuard no_grad;
    double vloss = 0;
    int vcount = 0;
    for (size_t k = 0; k < r.val_in.size(); k += opt.batch_size) {
      std::vector<AugmentedSample> vb(
          r.val_in.begin() + k, r.val_in.begin() + std::min(r.val_in.size(), k + opt.batch_size));
      const Batch x = make_batch(vb, r.device);
      const torch::Tensor logits = r.model->forward(x.images);
      vloss += seg_loss(logits, x.masks, r.lw).total.item<double>();
      ++vcount;
      const torch::Tensor pred = logits.argmax(1).to(torch::kU8).to(torch::kCPU).contiguous();
      for (int64_t i = 0; i < pred.size(0); ++i) {
        cv::Mat pm(opt.input_height, opt.input_width, CV_8UC1, pred[i].data_ptr<uint8_t>());
        per_image.push_back(seg_image_metrics(pm.clone(), vb[i].mask));
      }
    }
    rec.val_loss = vloss / std::max(1, vcount);
  }
  const SegSummary vs = summarize(per_image);
  rec.val_iou = vs.iou.mean;
  rec.val_dice = vs.dice.mean;
  rec.val_itpa = vs.itpa;
  rec.epoch_time_s = r.epoch_elapsed();
  return rec;
}

json card_extra(const SegRun& r, const SegEpochRecord& rec) {
  const auto& opt = r.opt;
  int64_t parameters = 0;
  for (const auto& p : r.model->parameters()) parameters += p.numel();
  return {{"input", "RGB float [B,3,H,W] in [0,1], H and W multiples of 32; normalisation inside"},
          {"output", "logits [B,2,H,W], class 1 = tool tip"},
          {"arch",
           {{"width_mult", r.arch.width_mult()},
            {"batch_norm", r.arch.batch_norm()},
            {"num_classes", r.arch.num_classes()},
            {"parameters", parameters}}},
          {"training",
           {{"config", r.config},
            {"train_images", r.train.size()},
            {"val_images", r.val.size()},
            {"epoch", rec.epoch},
            {"train_time_s", r.elapsed_before + r.call_elapsed()},
            {"device", opt.device},
            {"threads", opt.threads}}},
          {"metrics",
           {{"split", "validation"},
            {"selection", opt.keep_best ? "best validation IoU" : "last epoch"},
            {"val_iou", rec.val_iou},
            {"val_dice", rec.val_dice},
            {"val_itpa", rec.val_itpa},
            {"val_loss", rec.val_loss}}}};
}

// out/model.pt (TorchScript, traced on the CPU so the file loads on machines without a GPU) and
// its model card.
void export_model(SegRun& r, const SegEpochRecord& rec) {
  auto& model = r.model;
  if (!r.device.is_cpu()) model->to(torch::kCPU);
  const torch::Tensor example = torch::rand({1, 3, r.opt.input_height, r.opt.input_width});
  torch::jit::Module jm = trace_to_torchscript(
      *model, "UNet11", example, [&](const torch::Tensor& t) { return model->forward(t); });
  const std::string model_path = (r.out / "model.pt").string();
  jm.save(model_path + ".tmp");
  fs::rename(model_path + ".tmp", model_path);
  if (!r.device.is_cpu()) model->to(r.device);
  ModelCard card;
  card.kind = "segmentation";
  card.architecture = "unet11";
  card.input_height = r.opt.input_height;
  card.input_width = r.opt.input_width;
  card.extra_json = card_extra(r, rec).dump();
  write_model_card(model_path, card);
}

// The epoch's line in the history and the log; the model is exported when it is the best so far
// (or every epoch with keep_best off).
void record_epoch(SegRun& r, const SegEpochRecord& rec) {
  auto& st = r.st;
  st.history.push_back(rec);
  char line[200];
  std::snprintf(line, sizeof line,
                "epoch %d/%d: train loss %.4f | val loss %.4f IoU %.4f Dice %.4f ITPA %.3f | %s",
                rec.epoch, r.opt.epochs, rec.train_loss, rec.val_loss, rec.val_iou, rec.val_dice,
                rec.val_itpa, core::format_duration(rec.epoch_time_s).c_str());
  r.log << line << (rec.val_iou > st.best_val_iou ? "  (best)" : "") << "\n";
  const bool improved = rec.val_iou > st.best_val_iou;
  if (improved) {
    st.best_val_iou = rec.val_iou;
    st.best_epoch = rec.epoch;
  }
  if (r.main && (improved || !r.opt.keep_best)) export_model(r, rec);
}

// Clears the epoch's sums and saves the checkpoint with the epoch advanced, so a restart begins
// the next epoch; st.epoch itself is advanced by the caller's loop.
void finish_epoch(SegRun& r) {
  auto& st = r.st;
  st.next_batch = 0;
  st.sum_loss = st.sum_ce = st.sum_lovasz = st.sum_gdl = 0;
  st.sum_count = 0;
  st.epoch_time_s = 0;
  if (st.epoch + 1 == r.opt.epochs) st.complete = true;
  RunState next = st;
  next.epoch = st.epoch + 1;
  std::swap(st, next);
  save_checkpoint(r);
  std::swap(st, next);
  st.elapsed_s = next.elapsed_s;
}

}  // namespace

SegTrainResult train_segmentation(
    const SegTrainOptions& opt, const std::vector<data::SegmentationSample>& train,
    const std::vector<data::SegmentationSample>& val, const std::string& out_dir, std::ostream& log,
    const std::function<void(const std::vector<SegEpochRecord>&)>& on_epoch,
    const std::vector<data::SegmentationSample>& paste_sources) {
  opt.validate();
  if (train.empty()) throw std::invalid_argument("train_segmentation: no training samples");
  if (val.empty()) throw std::invalid_argument("train_segmentation: no validation samples");
  const torch::Device device = parse_device(opt.device);
  if (opt.threads > 0) torch::set_num_threads(opt.threads);

  std::ostream null_log(nullptr);  // the other ranks train silently
  SegRun r(opt, device, train, val, out_dir, opt.distributed.is_main() ? log : null_log);
  r.paste = paste_sources.empty() ? &train : &paste_sources;
  resume_or_restart(r);
  if (r.st.complete) {
    fill_result(r);
    return r.res;
  }
  r.val_in = validation_inputs(r);
  const std::int64_t remaining =
      static_cast<std::int64_t>(opt.epochs - r.st.epoch) * r.n_batches - r.st.next_batch;
  if (r.pg.world_size() > 1)
    r.log << "train_seg: " << r.pg.world_size() << " ranks (" << r.pg.backend() << ") x "
          << opt.batch_size << " images per step\n";
  core::Progress prog(remaining, "train_seg", "batches", r.log, 5.0);
  for (; r.st.epoch < opt.epochs; ++r.st.epoch) {
    if (!train_epoch(r, prog)) return r.res;
    record_epoch(r, validate_epoch(r));
    finish_epoch(r);
    if (on_epoch) on_epoch(r.st.history);
  }
  prog.finish();
  r.st.epoch = opt.epochs;
  fill_result(r);
  return r.res;
}

}  // namespace lapfov::perception
