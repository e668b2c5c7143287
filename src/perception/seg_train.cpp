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
#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/seg_loss.hpp"
#include "lapfov/perception/seg_metrics.hpp"
#include "lapfov/perception/unet11.hpp"

namespace lapfov::perception {
namespace fs = std::filesystem;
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
  augment.validate();
  if (augment.crop_height > 0 &&
      (augment.crop_height % 32 || augment.crop_width % 32 || augment.crop_height > input_height ||
       augment.crop_width > input_width))
    fail("crop size must be a multiple of 32 and fit inside the input size");
}

namespace {

// SplitMix64 finaliser: decorrelated seeds from (seed, epoch, index).
std::uint64_t mix(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  std::uint64_t z = a * 0x9E3779B97F4A7C15ull ^
                    (b + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
                    (c + 0x85EBCA77C2B2AE63ull) * 0x94D049BB133111EBull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::vector<size_t> epoch_order(size_t n, std::uint64_t seed, int epoch) {
  std::vector<size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(mix(seed, static_cast<std::uint64_t>(epoch), 0x5eedull));
  // Fisher-Yates with our own index draw: std::shuffle's use of the engine is unspecified.
  for (size_t i = n; i > 1; --i) std::swap(idx[i - 1], idx[rng() % i]);
  return idx;
}

json augment_json(const AugmentOptions& a) {
  return {{"enabled", a.enabled},
          {"hflip_p", a.hflip_p},
          {"vflip_p", a.vflip_p},
          {"scale_min", a.scale_min},
          {"scale_max", a.scale_max},
          {"rotate_deg", a.rotate_deg},
          {"brightness", a.brightness},
          {"contrast", a.contrast},
          {"hue_deg", a.hue_deg},
          {"gamma_min", a.gamma_min},
          {"gamma_max", a.gamma_max},
          {"blur_p", a.blur_p},
          {"blur_sigma_max_px", a.blur_sigma_max_px},
          {"noise_sigma_max", a.noise_sigma_max},
          {"crop", {a.crop_height, a.crop_width}},
          {"crop_tip_p", a.crop_tip_p}};
}

// Everything that changes the result (not device/threads/checkpoint cadence), as recorded in
// the model card; checkpoint_config() is what a resumed run must share.
json config_json(const SegTrainOptions& o, const UNet11Options& arch) {
  return {{"width_mult", arch.width_mult()},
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
          {"augment", augment_json(o.augment)}};
}

// The epochs already trained are a prefix of a longer run (nothing depends on the total), so a
// checkpoint may be continued with another `epochs`.
json checkpoint_config(json config) {
  config.erase("epochs");
  return config;
}

json record_json(const SegEpochRecord& r) {
  return {{"epoch", r.epoch},         {"train_loss", r.train_loss},
          {"train_ce", r.train_ce},   {"train_lovasz", r.train_lovasz},
          {"train_gdl", r.train_gdl}, {"val_loss", r.val_loss},
          {"val_iou", r.val_iou},     {"val_dice", r.val_dice},
          {"val_itpa", r.val_itpa},   {"epoch_time_s", r.epoch_time_s}};
}

SegEpochRecord record_from(const json& j) {
  SegEpochRecord r;
  r.epoch = j.at("epoch");
  r.train_loss = j.at("train_loss");
  r.train_ce = j.at("train_ce");
  r.train_lovasz = j.at("train_lovasz");
  r.train_gdl = j.at("train_gdl");
  r.val_loss = j.at("val_loss");
  r.val_iou = j.at("val_iou");
  r.val_dice = j.at("val_dice");
  r.val_itpa = j.at("val_itpa");
  r.epoch_time_s = j.at("epoch_time_s");
  return r;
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

json state_json(const RunState& s) {
  json h = json::array();
  for (const auto& r : s.history) h.push_back(record_json(r));
  return {
      {"epoch", s.epoch},           {"next_batch", s.next_batch},     {"sum_loss", s.sum_loss},
      {"sum_ce", s.sum_ce},         {"sum_lovasz", s.sum_lovasz},     {"sum_gdl", s.sum_gdl},
      {"sum_count", s.sum_count},   {"epoch_time_s", s.epoch_time_s}, {"elapsed_s", s.elapsed_s},
      {"best_epoch", s.best_epoch}, {"best_val_iou", s.best_val_iou}, {"history", h}};
}

RunState state_from(const json& j) {
  RunState s;
  s.epoch = j.at("epoch");
  s.next_batch = j.at("next_batch");
  s.sum_loss = j.at("sum_loss");
  s.sum_ce = j.at("sum_ce");
  s.sum_lovasz = j.at("sum_lovasz");
  s.sum_gdl = j.at("sum_gdl");
  s.sum_count = j.at("sum_count");
  s.epoch_time_s = j.at("epoch_time_s");
  s.elapsed_s = j.at("elapsed_s");
  s.best_epoch = j.at("best_epoch");
  s.best_val_iou = j.at("best_val_iou");
  for (const auto& r : j.at("history")) s.history.push_back(record_from(r));
  return s;
}

}  // namespace

SegTrainResult train_segmentation(
    const SegTrainOptions& opt, const std::vector<data::SegmentationSample>& train,
    const std::vector<data::SegmentationSample>& val, const std::string& out_dir, std::ostream& log,
    const std::function<void(const std::vector<SegEpochRecord>&)>& on_epoch) {
  opt.validate();
  if (train.empty()) throw std::invalid_argument("train_segmentation: no training samples");
  if (val.empty()) throw std::invalid_argument("train_segmentation: no validation samples");
  const torch::Device device = parse_device(opt.device);
  if (opt.threads > 0) torch::set_num_threads(opt.threads);
  const auto t_call = std::chrono::steady_clock::now();

  // Architecture, and the starting weights when fine-tuning.
  UNet11Options arch;
  arch.width_mult(opt.width_mult).batch_norm(opt.batch_norm);
  torch::jit::Module init;
  if (!opt.init_model.empty()) {
    ModelCard card;
    init = load_torchscript(opt.init_model, torch::kCPU, &card);
    const json extra = json::parse(card.extra_json);
    if (card.kind != "segmentation" || card.architecture != "unet11")
      throw std::invalid_argument(opt.init_model + ": not a UNet11 segmentation model");
    arch.width_mult(extra.at("arch").at("width_mult").get<double>())
        .batch_norm(extra.at("arch").at("batch_norm").get<bool>());
    log << "init: " << opt.init_model << " (width " << arch.width_mult() << ", batch norm "
        << (arch.batch_norm() ? "on" : "off") << ", from its card)\n";
  }
  const json config = config_json(opt, arch);

  torch::manual_seed(opt.seed);
  UNet11 model(arch);
  if (!opt.init_model.empty()) load_parameters_from(init, *model);
  model->to(device);

  torch::optim::Adam optim(model->parameters(), torch::optim::AdamOptions(opt.lr)
                                                    .betas({opt.beta1, opt.beta2})
                                                    .weight_decay(opt.weight_decay));
  const fs::path out(out_dir);
  fs::create_directories(out);
  const Checkpoint ckpt((out / "checkpoint").string());
  const std::vector<CheckpointModule> ckpt_modules{{"model", model.get()}};
  if (!opt.resume) ckpt.remove();
  RunState st;
  SegTrainResult res;
  if (ckpt.exists()) {
    st = state_from(ckpt.load(checkpoint_config(config), ckpt_modules, optim));
    st.complete = st.epoch >= opt.epochs;
    res.resumed = true;
    log << "resuming " << out_dir << " at epoch " << st.epoch + 1 << ", batch " << st.next_batch
        << (st.complete ? " (training already complete)" : "") << "\n";
  }

  const double elapsed_before = st.elapsed_s;
  auto call_elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_call).count();
  };
  auto save_checkpoint = [&] {
    st.elapsed_s = elapsed_before + call_elapsed();
    ckpt.save(checkpoint_config(config), state_json(st), ckpt_modules, optim);
  };
  auto fill_result = [&] {
    res.history = st.history;
    res.best_epoch = st.best_epoch;
    res.best_val_iou = st.best_val_iou;
    res.train_time_s = st.elapsed_s;
    res.complete = st.complete;
    res.model_path = (out / "model.pt").string();
  };
  if (st.complete) {
    fill_result();
    return res;
  }

  // Validation inputs are fixed: resized once, no augmentation.
  AugmentOptions no_aug;
  no_aug.enabled = false;
  std::vector<AugmentedSample> val_in;
  std::mt19937_64 unused(0);
  for (const auto& s : val)
    val_in.push_back(
        augment_sample(s.image, s.mask, opt.input_height, opt.input_width, no_aug, unused));

  const SegLossWeights lw{opt.w_ce, opt.w_lovasz, opt.w_gdl};
  const int n_batches = static_cast<int>((train.size() + opt.batch_size - 1) / opt.batch_size);
  const std::int64_t remaining =
      static_cast<std::int64_t>(opt.epochs - st.epoch) * n_batches - st.next_batch;
  core::Progress prog(remaining, "train_seg", "batches", log, 5.0);
  int steps_this_call = 0;

  for (; st.epoch < opt.epochs; ++st.epoch) {
    const auto t_epoch = std::chrono::steady_clock::now();
    const double epoch_time_before = st.epoch_time_s;
    auto epoch_elapsed = [&] {
      return epoch_time_before +
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t_epoch).count();
    };
    const std::vector<size_t> order = epoch_order(train.size(), opt.seed, st.epoch);
    model->train();
    for (int b = st.next_batch; b < n_batches; ++b) {
      std::vector<AugmentedSample> batch;
      for (size_t k = static_cast<size_t>(b) * opt.batch_size;
           k < std::min(train.size(), static_cast<size_t>(b + 1) * opt.batch_size); ++k) {
        std::mt19937_64 rng(mix(opt.seed, static_cast<std::uint64_t>(st.epoch) + 1, order[k]));
        batch.push_back(augment_sample(train[order[k]].image, train[order[k]].mask,
                                       opt.input_height, opt.input_width, opt.augment, rng));
      }
      const Batch x = make_batch(batch, device);
      optim.zero_grad();
      const SegLossTerms loss = seg_loss(model->forward(x.images), x.masks, lw);
      loss.total.backward();
      optim.step();
      const double l = loss.total.item<double>();
      if (!std::isfinite(l))
        throw std::runtime_error("training diverged: non-finite loss at epoch " +
                                 std::to_string(st.epoch + 1) + ", batch " + std::to_string(b));
      st.sum_loss += l;
      st.sum_ce += loss.ce.item<double>();
      st.sum_lovasz += loss.lovasz.item<double>();
      st.sum_gdl += loss.gdl.item<double>();
      st.sum_count += 1;
      st.next_batch = b + 1;
      ++steps_this_call;
      char extra[96];
      std::snprintf(extra, sizeof extra, "epoch %d/%d loss %.4f", st.epoch + 1, opt.epochs,
                    st.sum_loss / st.sum_count);
      prog.advance(1, extra);
      const bool stop = opt.stop_after_batches > 0 && steps_this_call >= opt.stop_after_batches;
      if (st.next_batch % opt.checkpoint_every_batches == 0 || stop) {
        st.epoch_time_s = epoch_elapsed();
        save_checkpoint();
      }
      if (stop) {
        log << "stopping after " << steps_this_call << " batches (stop_after_batches)\n";
        res.stopped_early = true;
        fill_result();
        return res;
      }
    }

    // Validation (paper Table I metrics on the validation split, at the network input size).
    model->eval();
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
      for (size_t k = 0; k < val_in.size(); k += opt.batch_size) {
        std::vector<AugmentedSample> vb(
            val_in.begin() + k, val_in.begin() + std::min(val_in.size(), k + opt.batch_size));
        const Batch x = make_batch(vb, device);
        const torch::Tensor logits = model->forward(x.images);
        vloss += seg_loss(logits, x.masks, lw).total.item<double>();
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
    rec.epoch_time_s = epoch_elapsed();
    st.history.push_back(rec);
    char line[200];
    std::snprintf(line, sizeof line,
                  "epoch %d/%d: train loss %.4f | val loss %.4f IoU %.4f Dice %.4f ITPA %.3f | %s",
                  rec.epoch, opt.epochs, rec.train_loss, rec.val_loss, rec.val_iou, rec.val_dice,
                  rec.val_itpa, core::format_duration(rec.epoch_time_s).c_str());
    log << line << (rec.val_iou > st.best_val_iou ? "  (best)" : "") << "\n";

    const bool improved = rec.val_iou > st.best_val_iou;
    if (improved) {
      st.best_val_iou = rec.val_iou;
      st.best_epoch = rec.epoch;
    }
    if (improved || !opt.keep_best) {
      // Export on the CPU so the file loads on machines without a GPU.
      if (!device.is_cpu()) model->to(torch::kCPU);
      const torch::Tensor example = torch::rand({1, 3, opt.input_height, opt.input_width});
      torch::jit::Module jm = trace_to_torchscript(
          *model, "UNet11", example, [&](const torch::Tensor& t) { return model->forward(t); });
      const std::string model_path = (out / "model.pt").string();
      jm.save(model_path + ".tmp");
      fs::rename(model_path + ".tmp", model_path);
      if (!device.is_cpu()) model->to(device);
      ModelCard card;
      card.kind = "segmentation";
      card.architecture = "unet11";
      card.input_height = opt.input_height;
      card.input_width = opt.input_width;
      json extra = {
          {"input", "RGB float [B,3,H,W] in [0,1], H and W multiples of 32; normalisation inside"},
          {"output", "logits [B,2,H,W], class 1 = tool tip"},
          {"arch",
           {{"width_mult", arch.width_mult()},
            {"batch_norm", arch.batch_norm()},
            {"num_classes", arch.num_classes()},
            {"parameters",
             [&] {
               int64_t n = 0;
               for (const auto& p : model->parameters()) n += p.numel();
               return n;
             }()}}},
          {"training",
           {{"config", config},
            {"train_images", train.size()},
            {"val_images", val.size()},
            {"epoch", rec.epoch},
            {"train_time_s", elapsed_before + call_elapsed()},
            {"device", opt.device},
            {"threads", opt.threads}}},
          {"metrics",
           {{"split", "validation"},
            {"selection", opt.keep_best ? "best validation IoU" : "last epoch"},
            {"val_iou", rec.val_iou},
            {"val_dice", rec.val_dice},
            {"val_itpa", rec.val_itpa},
            {"val_loss", rec.val_loss}}}};
      card.extra_json = extra.dump();
      write_model_card(model_path, card);
    }
    st.next_batch = 0;
    st.sum_loss = st.sum_ce = st.sum_lovasz = st.sum_gdl = 0;
    st.sum_count = 0;
    st.epoch_time_s = 0;
    if (st.epoch + 1 == opt.epochs) st.complete = true;
    {
      // Save with epoch advanced so a restart begins the next epoch.
      RunState next = st;
      next.epoch = st.epoch + 1;
      std::swap(st, next);
      save_checkpoint();
      std::swap(st, next);
      st.elapsed_s = next.elapsed_s;
    }
    if (on_epoch) on_epoch(st.history);
  }
  prog.finish();
  st.epoch = opt.epochs;
  fill_result();
  return res;
}

}  // namespace lapfov::perception
