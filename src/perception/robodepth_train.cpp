#include "lapfov/perception/robodepth_train.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <list>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/core/progress.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/pair_sampler.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/checkpoint.hpp"
#include "lapfov/perception/depth_metrics.hpp"
#include "lapfov/perception/depth_net.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/distributed.hpp"
#include "lapfov/perception/model_card.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/robodepth_loss.hpp"
#include "lapfov/perception/warp.hpp"

namespace lapfov::perception {

namespace fs = std::filesystem;

void RoboDepthLossOptions::validate() const {
  if (!(alpha >= 0.0 && alpha <= 1.0)) throw std::invalid_argument("loss.alpha must be in [0, 1]");
  if (!(mu >= 0.0) || !(lambda >= 0.0))
    throw std::invalid_argument("loss.mu and loss.lambda must be >= 0");
  if (num_scales < 1 || num_scales > DepthNetOptions::kNumScales)
    throw std::invalid_argument("loss.num_scales must be in [1, 4]");
  if (smoothness_on != "depth" && smoothness_on != "norm_disp")
    throw std::invalid_argument("loss.smoothness_on must be 'depth' or 'norm_disp', got '" +
                                smoothness_on + "'");
  if (brightness != "none" && brightness != "gain")
    throw std::invalid_argument("loss.brightness must be 'none' or 'gain', got '" + brightness +
                                "'");
  if (!(tool_weight >= 0.0 && std::isfinite(tool_weight)))
    throw std::invalid_argument("loss.tool_weight must be a finite value >= 0");
  if (tool_dilate_px < 0 || tool_dilate_px > 16)
    throw std::invalid_argument("loss.tool_dilate_px must be in [0, 16]");
}

void RoboDepthTrainOptions::validate() const {
  net.validate();
  loss.validate();
  DepthNetOptions::check_input_size(width, height, "height and width");
  if (epochs < 1) throw std::invalid_argument("epochs must be >= 1");
  if (batch_size < 1) throw std::invalid_argument("batch_size must be >= 1");
  if (!(learning_rate > 0.0)) throw std::invalid_argument("learning_rate must be > 0");
  if (!(translation_scale > 0.0)) throw std::invalid_argument("translation_scale must be > 0");
  if (max_pairs_per_epoch < 0) throw std::invalid_argument("max_pairs_per_epoch must be >= 0");
  if (!(ema_decay >= 0.0 && ema_decay < 1.0))
    throw std::invalid_argument("ema_decay must be in [0, 1)");
  if (max_level >= 0 && max_level < min_level)
    throw std::invalid_argument("max_level must be >= min_level (or -1)");
  if (!(hflip_p >= 0.0 && hflip_p <= 1.0)) throw std::invalid_argument("hflip_p must be in [0, 1]");
  if (!(color_jitter >= 0.0 && color_jitter < 1.0))
    throw std::invalid_argument("color_jitter must be in [0, 1)");
  if (pair_sampling != "uniform" && pair_sampling != "level")
    throw std::invalid_argument("pair_sampling must be 'uniform' or 'level', got '" +
                                pair_sampling + "'");
  distributed.validate();
}

void validate_training_sequence(const std::string& where,
                                const std::vector<Eigen::Matrix4d>& T_base_ee,
                                const Eigen::Matrix4d& T_ee_cam, const RoboDepthTrainOptions& o) {
  const int n = static_cast<int>(T_base_ee.size());
  if (n < 2)
    throw data::DataError(where + ": " + std::to_string(n) +
                          " frame(s); RoboDepth needs at least 2 posed frames to form a pair");
  std::string why;
  if (!core::is_rigid(T_ee_cam, 1e-5, &why))
    throw data::DataError(where + ": T_ee_cam: not a rigid transform (" + why + ")");
  if (T_ee_cam.topRightCorner<3, 1>().norm() > o.max_plausible_translation_m)
    throw data::DataError(where + ": T_ee_cam: translation " +
                          std::to_string(T_ee_cam.topRightCorner<3, 1>().norm()) +
                          " m is implausible; are the poses in millimetres? (SI units expected)");
  double max_t = 0.0, max_baseline = 0.0, max_angle = 0.0;
  const Eigen::Matrix4d& T0 = T_base_ee.front();
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix4d& T = T_base_ee[i];
    max_t = std::max(max_t, T.topRightCorner<3, 1>().norm());
    const Eigen::Matrix4d Tc0 = T0 * T_ee_cam, Tci = T * T_ee_cam;
    max_baseline =
        std::max(max_baseline, (Tci.topRightCorner<3, 1>() - Tc0.topRightCorner<3, 1>()).norm());
    const Eigen::Matrix3d dR = Tc0.topLeftCorner<3, 3>().transpose() * Tci.topLeftCorner<3, 3>();
    max_angle = std::max(max_angle, std::acos(std::clamp((dR.trace() - 1.0) / 2.0, -1.0, 1.0)));
  }
  if (max_t > o.max_plausible_translation_m) {
    std::ostringstream os;
    os << where << ": T_base_ee: translation up to " << max_t << " m exceeds "
       << o.max_plausible_translation_m
       << " m (a UR5 reaches 0.85 m); the poses look like millimetres, convert them to metres";
    throw data::DataError(os.str());
  }
  if (max_baseline < o.min_baseline_m) {
    std::ostringstream os;
    os << where << ": T_base_ee: the camera never moves more than " << max_baseline
       << " m (rotation " << max_angle
       << " rad); all poses (nearly) identical, no baseline to recover metric depth from";
    throw data::DataError(os.str());
  }
}

namespace {

Eigen::Matrix4d scaled_translation(Eigen::Matrix4d T, double s) {
  T.topRightCorner<3, 1>() *= s;
  return T;
}

struct SequenceInfo {
  int file = 0;
  std::string name;
  data::SequenceMeta meta;
  std::vector<Eigen::Matrix4d> T_base_cam;
  Eigen::Matrix3d K_net;  ///< intrinsics at the network resolution
  torch::Tensor fov;      ///< [1,H,W] image circle of the scope at network resolution
};

// The scope's image circle from three frames spread over the sequence (see scope_fov_mask).
torch::Tensor fov_mask(const data::SequenceFile& file, const std::string& name, int n, int width,
                       int height) {
  std::vector<cv::Mat> frames;
  for (int i : {0, n / 2, n - 1})
    frames.push_back(file.read_frame(name, i, data::FrameFields::image_only()).image);
  cv::Mat f;
  scope_fov_mask(frames, width, height).convertTo(f, CV_32F, 1.0 / 255.0);
  return torch::from_blob(f.data, {1, height, width}, torch::kFloat32).clone();
}

// Small LRU cache of preprocessed frames: pairs re-use frames heavily (each frame appears in up
// to ~2*log2(N) pairs), so this saves most HDF5 reads without holding a dataset in memory.
// Entries are [3,H,W] RGB, or [4,H,W] with the tool mask (0/1, area-resized) as a fourth channel
// when with_tool_mask is set (loss.tool_weight).
class FrameCache {
 public:
  FrameCache(const std::vector<data::SequenceFile>& files, int width, int height, size_t capacity,
             bool with_tool_mask)
      : files_(files), w_(width), h_(height), cap_(capacity), tool_(with_tool_mask) {}

  torch::Tensor get(int file, const std::string& seq, int i) {
    const std::string key = std::to_string(file) + "/" + seq + "/" + std::to_string(i);
    auto it = map_.find(key);
    if (it != map_.end()) {
      order_.splice(order_.begin(), order_, it->second.second);
      return it->second.first;
    }
    const data::Frame fr = files_[file].read_frame(
        seq, i, tool_ ? data::FrameFields::tool_mask_only() : data::FrameFields::image_only());
    auto t = rgb_to_tensor(fr.image, w_, h_)[0];
    if (tool_) {
      if (fr.tool_mask.empty())  // open_sequences has checked has_tool_mask
        throw data::DataError(files_[file].path() + ": /sequences/" + seq + ": frame " +
                              std::to_string(i) + " has no tool_mask");
      cv::Mat m;
      cv::resize(fr.tool_mask, m, cv::Size(w_, h_), 0, 0, cv::INTER_AREA);
      m.convertTo(m, CV_32F, 1.0 / 255.0);
      t = torch::cat({t, torch::from_blob(m.data, {1, h_, w_}, torch::kFloat32).clone()});
    }
    order_.push_front(key);
    map_[key] = {t, order_.begin()};
    if (map_.size() > cap_) {
      map_.erase(order_.back());
      order_.pop_back();
    }
    return t;
  }

 private:
  const std::vector<data::SequenceFile>& files_;
  int w_, h_;
  size_t cap_;
  bool tool_;
  std::list<std::string> order_;
  std::unordered_map<std::string, std::pair<torch::Tensor, std::list<std::string>::iterator>> map_;
};

std::vector<SequenceInfo> open_sequences(const std::vector<data::SequenceFile>& files,
                                         const RoboDepthTrainOptions& o, bool validate_poses) {
  std::vector<SequenceInfo> out;
  for (size_t f = 0; f < files.size(); ++f) {
    for (const auto& name : files[f].names()) {
      SequenceInfo s;
      s.file = static_cast<int>(f);
      s.name = name;
      s.meta = files[f].meta(name);
      const std::string where = files[f].path() + ": /sequences/" + name;
      std::vector<Eigen::Matrix4d> T_base_ee;
      for (const auto& T : files[f].poses(name))
        T_base_ee.push_back(scaled_translation(T, o.translation_scale));
      const Eigen::Matrix4d T_ee_cam = scaled_translation(s.meta.T_ee_cam, o.translation_scale);
      if (validate_poses) validate_training_sequence(where, T_base_ee, T_ee_cam, o);
      if (validate_poses && o.loss.tool_weight > 0.0 && !s.meta.has_tool_mask)
        throw data::DataError(where +
                              ": no tool_mask, which loss.tool_weight needs (set it to 0, or "
                              "add the instrument masks, e.g. from the tool segmenter)");
      if (!s.meta.dist.empty() &&
          std::any_of(s.meta.dist.begin(), s.meta.dist.end(), [](double d) { return d != 0.0; }))
        throw data::DataError(where +
                              ": dist: RoboDepth's warping assumes undistorted images; "
                              "undistort the frames on import");
      for (const auto& T : T_base_ee) s.T_base_cam.push_back(T * T_ee_cam);
      s.K_net = scale_intrinsics(s.meta.K, s.meta.width, s.meta.height, o.width, o.height);
      s.fov = fov_mask(files[f], name, s.meta.num_frames, o.width, o.height);
      out.push_back(std::move(s));
    }
  }
  return out;
}

struct ValResult {
  double tip_abs_rel = -1.0, dense_abs_rel = -1.0;
  int frames = 0;
};

ValResult validate_model(DepthNet& net, const std::vector<data::SequenceFile>& files,
                         const RoboDepthTrainOptions& o) {
  ValResult r;
  std::vector<std::tuple<int, std::string, int>> frames;
  for (size_t f = 0; f < files.size(); ++f)
    for (const auto& name : files[f].names()) {
      const auto& m = files[f].meta(name);
      if (!m.has_depth) continue;
      for (int i = 0; i < m.num_frames; ++i) frames.emplace_back(static_cast<int>(f), name, i);
    }
  if (frames.empty()) return r;
  const size_t take =
      std::min<size_t>(frames.size(), static_cast<size_t>(std::max(1, o.val_max_frames)));
  std::vector<TipDepthSample> tips;
  std::map<std::string, cv::Mat> fovs;
  DenseDepthAccumulator dense(o.net.min_depth_m, o.net.max_depth_m);
  const bool was_training = net->is_training();
  net->eval();
  torch::NoGradGuard ng;
  for (size_t k = 0; k < take; ++k) {
    const auto& [f, name, i] = frames[k * frames.size() / take];
    const data::Frame fr = files[f].read_frame(name, i, data::FrameFields::depth_and_tip());
    auto x = rgb_to_tensor(fr.image, o.width, o.height);
    auto d = net->forward_depth(x).contiguous();
    cv::Mat depth(o.height, o.width, CV_32FC1, d.data_ptr<float>());
    cv::Mat up;
    cv::resize(depth, up, fr.depth.size(), 0, 0, cv::INTER_LINEAR);
    // Ground truth in the training's length unit: with every translation scaled by s the same
    // images show a scene s times as large, so a correct model predicts s times the logged depth.
    const cv::Mat gt_depth = o.translation_scale == 1.0 ? fr.depth : fr.depth * o.translation_scale;
    const std::string key = std::to_string(f) + "/" + name;
    if (!fovs.count(key)) {
      const auto& m = files[f].meta(name);
      std::vector<cv::Mat> fr3;
      for (int j : {0, m.num_frames / 2, m.num_frames - 1})
        fr3.push_back(files[f].read_frame(name, j, data::FrameFields::image_only()).image);
      fovs[key] = scope_fov_mask(fr3, m.width, m.height);
    }
    dense.add(up, gt_depth, fovs[key]);
    if (!fr.tip_mask.empty()) {
      const double gt = median_in_mask(gt_depth, fr.tip_mask);
      const double pr = median_in_mask(up, fr.tip_mask);
      if (std::isfinite(gt) && std::isfinite(pr)) tips.push_back({gt, pr});
    }
  }
  if (was_training) net->train();
  r.frames = static_cast<int>(take);
  r.dense_abs_rel = dense.result().frames ? dense.result().abs_rel : -1.0;
  if (!tips.empty()) {
    double s = 0;
    for (const auto& t : tips) s += std::abs(t.pred_m - t.gt_m) / t.gt_m;
    r.tip_abs_rel = s / tips.size();
  }
  return r;
}

nlohmann::json options_json(const RoboDepthTrainOptions& o) {
  nlohmann::json j;
  j["net"] = {{"width_mult", o.net.width_mult},
              {"min_depth_m", o.net.min_depth_m},
              {"max_depth_m", o.net.max_depth_m},
              {"init_depth_m", o.net.init_depth_m}};
  j["loss"] = {{"alpha", o.loss.alpha},
               {"mu", o.loss.mu},
               {"lambda", o.loss.lambda},
               {"num_scales", o.loss.num_scales},
               {"smoothness_on", o.loss.smoothness_on},
               {"brightness", o.loss.brightness},
               {"tool_weight", o.loss.tool_weight},
               {"tool_dilate_px", o.loss.tool_dilate_px}};
  j["height"] = o.height;
  j["width"] = o.width;
  j["epochs"] = o.epochs;
  j["batch_size_pairs"] = o.batch_size;
  j["learning_rate"] = o.learning_rate;
  j["lr_step_epochs"] = o.lr_step_epochs;
  j["lr_gamma"] = o.lr_gamma;
  j["max_pairs_per_epoch"] = o.max_pairs_per_epoch;
  j["min_level"] = o.min_level;
  j["max_level"] = o.max_level;
  j["pair_sampling"] = o.pair_sampling;
  j["hflip_p"] = o.hflip_p;
  j["color_jitter"] = o.color_jitter;
  j["seed"] = o.seed;
  j["translation_scale"] = o.translation_scale;
  j["grad_clip_norm"] = o.grad_clip_norm;
  j["ema_decay"] = o.ema_decay;
  if (o.freeze_batch_norm) j["freeze_batch_norm"] = true;
  // Data-parallel: the global batch is batch_size * world_size pairs.
  if (o.distributed.world_size > 1) j["world_size"] = o.distributed.world_size;
  return j;
}

// What a resumed run must share with the checkpoint: the options that change the weights and the
// training files. The epochs already trained are a prefix of a longer run (the lr schedule
// depends on the epoch, not the total), so `epochs` may differ.
nlohmann::json checkpoint_config(const RoboDepthTrainOptions& o,
                                 const std::vector<std::string>& train_files) {
  nlohmann::json j = options_json(o);
  j.erase("epochs");
  j["data"] = train_files;
  return j;
}

// S after level filtering: (sequence index, pair), each pair's level for level-balanced draws,
// and how many pairs and steps an epoch takes.
struct PairSet {
  std::vector<std::pair<int, data::FramePair>> pairs;
  std::vector<int> levels;
  int per_epoch = 0, steps_per_epoch = 0;
};

PairSet level_filtered_pairs(const std::vector<SequenceInfo>& seqs,
                             const RoboDepthTrainOptions& o) {
  PairSet s;
  for (size_t q = 0; q < seqs.size(); ++q)
    for (const auto& p : data::hierarchical_pairs(seqs[q].meta.num_frames))
      if (p.level >= o.min_level && (o.max_level < 0 || p.level <= o.max_level))
        s.pairs.emplace_back(static_cast<int>(q), p);
  if (s.pairs.empty())
    throw std::invalid_argument("train_robodepth: no pairs after level filtering");
  for (const auto& sp : s.pairs) s.levels.push_back(sp.second.level);
  const int n = static_cast<int>(s.pairs.size());
  s.per_epoch = o.max_pairs_per_epoch > 0 ? std::min<int>(o.max_pairs_per_epoch, n) : n;
  const int global_batch = o.batch_size * o.distributed.world_size;
  s.steps_per_epoch = (s.per_epoch + global_batch - 1) / global_batch;
  return s;
}

std::vector<data::SequenceFile> open_files(const std::vector<std::string>& paths) {
  std::vector<data::SequenceFile> files;
  for (const auto& p : paths) files.emplace_back(p);
  return files;
}

// One training run, built in place: its data, networks, optimizer and sampler, and the state the
// checkpoint keeps. The steps below (resume, epoch, validation, save, export) work on it.
struct DepthRun {
  DepthRun(const RoboDepthTrainOptions& options, const std::vector<std::string>& train,
           const std::vector<std::string>& val, const std::string& out, std::ostream& os);
  DepthRun(const DepthRun&) = delete;
  DepthRun& operator=(const DepthRun&) = delete;

  double elapsed() const {
    return prior_seconds +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  const RoboDepthTrainOptions& o;
  const std::vector<std::string>& train_files;
  const std::vector<std::string>& val_files;
  const std::string& out_dir;
  std::ostream& log;  ///< rank 0's log; the other ranks' is a null stream
  ProcessGroup pg;    ///< one process: an identity
  const bool main;    ///< rank 0: the one that writes out_dir
  std::vector<data::SequenceFile> files, vfiles;
  std::vector<SequenceInfo> seqs;
  PairSet pairs;
  FrameCache cache;
  // The averaged copy (ema_decay > 0) is what gets validated and exported; it never trains.
  bool use_ema;
  DepthNet net, ema;
  torch::optim::Adam opt;
  // The epoch's pair order comes from `rng` (the same on every rank; the checkpoint keeps it, so a
  // resumed run continues the same draws); mirroring and colour jitter come from
  // sample_seed(seed, epoch, pair), whichever rank trains the pair.
  std::mt19937 rng;
  Checkpoint ckpt;
  std::vector<CheckpointModule> ckpt_modules;
  nlohmann::json ckpt_config;
  std::string best_path, curves_path, vcurves_path;
  int start_epoch = 0;
  long step = 0;
  double prior_seconds = 0.0;
  int best_epoch = 0;  // epoch of the lowest validation tip AbsRel so far, weights in best.pt
  double best_val = -1.0;
  // Curves live in memory (a few thousand rows) and are re-written whole after every epoch, so
  // a resumed run continues the same files.
  RoboDepthCurves curves;
  RoboDepthTrainResult res;
  std::chrono::steady_clock::time_point t0;  ///< when this call began training
};

DepthRun::DepthRun(const RoboDepthTrainOptions& options, const std::vector<std::string>& train,
                   const std::vector<std::string>& val, const std::string& out, std::ostream& os)
    : o(options),
      train_files(train),
      val_files(val),
      out_dir(out),
      log(os),
      pg(o.distributed),
      main(pg.is_main()),
      files(open_files(train)),
      vfiles(open_files(val)),
      seqs(open_sequences(files, o, true)),
      pairs(level_filtered_pairs(seqs, o)),
      cache(files, o.width, o.height, 512, o.loss.tool_weight > 0.0),
      use_ema(o.ema_decay > 0.0),
      net(o.net),
      ema(o.net),
      opt(net->parameters(), torch::optim::AdamOptions(o.learning_rate).betas({0.9, 0.999})),
      rng(o.seed),
      ckpt(out + "/checkpoint"),
      ckpt_config(checkpoint_config(o, train)),
      best_path(out + "/best.pt"),
      curves_path(out + "/curves.csv"),
      vcurves_path(out + "/val_curves.csv") {
  net->train();
  ema->eval();
  ckpt_modules.push_back({"model", net.get()});
  if (use_ema) ckpt_modules.push_back({"ema", ema.get()});
  res.num_pairs = static_cast<int>(pairs.pairs.size());
}

// A fresh start deletes the previous checkpoint and best.pt; a resumed run restores the weights,
// the optimizer, both generators and the counters from the checkpoint.
void resume_or_restart(DepthRun& r) {
  if (!r.o.resume && r.main) {
    r.ckpt.remove();
    fs::remove(r.best_path);
  }
  r.pg.check_same(0, "the start");  // no rank looks for the checkpoint before rank 0 removed it
  if (r.use_ema) ema_update(*r.ema, *r.net, 0.0);
  if (!r.ckpt.exists()) return;
  const auto st = r.ckpt.load(r.ckpt_config, r.ckpt_modules, r.opt);
  r.start_epoch = st.at("epochs_done").get<int>();
  r.step = st.at("steps").get<long>();
  r.prior_seconds = st.at("train_seconds").get<double>();
  r.best_epoch = st.at("best_val_epoch").get<int>();
  r.best_val = st.at("best_val_tip_abs_rel").get<double>();
  if (r.best_epoch > 0 && !fs::exists(r.best_path)) r.best_epoch = 0, r.best_val = -1.0;
  std::istringstream rng_state(st.at("rng").get<std::string>());
  if (!(rng_state >> r.rng)) throw std::runtime_error(r.ckpt.dir() + ": unreadable sampler state");
  r.log << "resuming from " << r.ckpt.dir() << " after epoch " << r.start_epoch << " (step "
        << r.step << ")" << (r.start_epoch >= r.o.epochs ? ", training already complete" : "")
        << "\n";
}

// Rows of epochs after `last_epoch` (written before a save that did not complete) go.
void read_curve_rows(const std::string& path, int last_epoch,
                     std::vector<std::vector<double>>& rows) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    if (!row.empty() && row[0] <= last_epoch) rows.push_back(row);
  }
}

void write_curve_rows(const std::string& path, const std::string& header,
                      const std::vector<std::vector<double>>& rows) {
  std::ostringstream out;
  out << header << "\n";
  out.precision(8);
  for (const auto& r : rows) {
    for (size_t i = 0; i < r.size(); ++i) out << (i ? "," : "") << r[i];
    out << "\n";
  }
  write_file_atomic(path, out.str());
}

// The curves of the epochs the checkpoint holds, and the result as they left it.
void restore_curves(DepthRun& r) {
  if (r.start_epoch > 0) {
    read_curve_rows(r.curves_path, r.start_epoch, r.curves.train);
    read_curve_rows(r.vcurves_path, r.start_epoch, r.curves.val);
  }
  r.res.epochs_run = r.start_epoch;
  if (!r.curves.train.empty()) r.res.final_loss = r.curves.train.back()[2];
  if (!r.curves.val.empty()) {
    r.res.val_tip_abs_rel = r.curves.val.back()[2];
    r.res.val_dense_abs_rel = r.curves.val.back()[3];
  }
}

// The epoch's pairs: a level-balanced or a uniform random subset of S, drawn from r.rng.
std::vector<int> epoch_order(DepthRun& r) {
  if (r.o.pair_sampling == "level")
    return data::level_balanced_subset(r.pairs.levels, r.pairs.per_epoch, r.rng);
  std::vector<int> order(r.pairs.pairs.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), r.rng);
  order.resize(r.pairs.per_epoch);
  return order;
}

// One step's views, target and source [B,3,H,W] with their K, T_src_tgt and image circles;
// pixel_weight is defined with loss.tool_weight.
struct ViewBatch {
  torch::Tensor target, source, K, T, fov, pixel_weight;
  torch::Tensor jitter;  ///< [B,3] uniforms of each view's colour jitter (color_jitter > 0)
  int views = 0;
};

// Both directions of every pair of order[b0, b1) (Siamese): n is reconstructed from m with D_n,
// and m from n with D_m; one network with shared weights predicts both depths in one pass.
ViewBatch make_views(DepthRun& r, const std::vector<int>& order, int b0, int b1, int epoch) {
  const auto& o = r.o;
  std::vector<torch::Tensor> tgt, src, Ks, Ts, fovs;
  std::vector<float> jitter;
  for (int b = b0; b < b1; ++b) {
    const auto& [si, p] = r.pairs.pairs[order[b]];
    const auto& s = r.seqs[si];
    auto Im = r.cache.get(s.file, s.name, p.m), In = r.cache.get(s.file, s.name, p.n);
    Eigen::Matrix4d T_m_n = core::inverse(s.T_base_cam[p.m]) * s.T_base_cam[p.n];
    Eigen::Matrix3d K_pair = s.K_net;
    auto fov_pair = s.fov;
    // The pair's own draws: the same whichever rank or step trains it.
    std::mt19937_64 draws(sample_seed(o.seed, static_cast<std::uint64_t>(epoch) + 1,
                                      static_cast<std::uint64_t>(order[b])));
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const bool flip = o.hflip_p > 0.0 && u01(draws) < o.hflip_p;
    for (int k = 0; k < 6 && o.color_jitter > 0.0; ++k)
      jitter.push_back(static_cast<float>(u01(draws)));
    if (flip) {  // the mirrored scene
      Im = Im.flip({-1});
      In = In.flip({-1});
      fov_pair = fov_pair.flip({-1});
      K_pair = mirror_intrinsics(K_pair, o.width);
      T_m_n = mirror_pose(T_m_n);
    }
    tgt.push_back(In);
    src.push_back(Im);
    Ts.push_back(to_tensor(T_m_n));
    tgt.push_back(Im);
    src.push_back(In);
    Ts.push_back(to_tensor(core::inverse(T_m_n)));
    Ks.push_back(to_tensor(K_pair));
    Ks.push_back(to_tensor(K_pair));
    fovs.push_back(fov_pair);
    fovs.push_back(fov_pair);
  }
  ViewBatch v;
  v.views = static_cast<int>(tgt.size());
  if (v.views == 0) return v;  // a rank without a share of the last step
  if (!jitter.empty())
    v.jitter = torch::from_blob(jitter.data(), {v.views, 3}, torch::kFloat32).clone();
  v.target = torch::stack(tgt);
  v.source = torch::stack(src);
  if (o.loss.tool_weight > 0.0) {  // the fourth channel is the view's tool mask
    v.pixel_weight =
        tool_weight_map(v.target.narrow(1, 3, 1), o.loss.tool_weight, o.loss.tool_dilate_px);
    v.target = v.target.narrow(1, 0, 3);
    v.source = v.source.narrow(1, 0, 3);
  }
  v.K = torch::stack(Ks);
  v.T = torch::stack(Ts);
  v.fov = torch::stack(fovs);
  return v;
}

// The step's loss terms over the whole global batch (summed over the ranks).
struct StepLoss {
  double total = 0.0, reconstruction = 0.0, smoothness = 0.0;
};

// This rank's shares of the global batch's loss terms: with one process the terms themselves;
// with several, L_re normalised by the valid pixels of all ranks and the smoothness (a per-view
// mean) weighted by this rank's share of the views, so that the ranks' losses, and gradients,
// sum to the global batch's. Undefined tensors for a rank without views.
RoboDepthLossTerms rank_loss(DepthRun& r, const RoboDepthLossTerms& t, int views,
                             int global_views) {
  const auto& o = r.o;
  if (r.pg.world_size() == 1) return t;
  const int S = o.loss.num_scales;
  std::vector<double> w(S, 0.0);
  for (int s = 0; s < S && views > 0; ++s) w[s] = t.reconstruction_weight[s].item<double>();
  w = r.pg.sum(w);
  RoboDepthLossTerms mine;
  if (views == 0) return mine;
  mine.reconstruction = torch::zeros({}, t.total.options());
  for (int s = 0; s < S; ++s)
    mine.reconstruction = mine.reconstruction + t.reconstruction_sum[s] / std::max(1.0, w[s]);
  mine.reconstruction = mine.reconstruction / S;
  mine.smoothness = t.smoothness * (static_cast<double>(views) / global_views);
  mine.total = o.loss.mu * mine.reconstruction + o.loss.lambda * mine.smoothness;
  return mine;
}

// One optimizer step on this rank's views `v` of a global batch of `global_views`, then the weight
// average; throws when the loss is not finite.
StepLoss train_step(DepthRun& r, const ViewBatch& v, int global_views) {
  const auto& o = r.o;
  RoboDepthLossTerms terms;
  if (v.views > 0) {
    auto disps = r.net->forward(jitter_colours(v.target, o.color_jitter, v.jitter));
    std::vector<torch::Tensor> depths;
    for (const auto& d : disps)
      depths.push_back(disp_to_depth(d, o.net.min_depth_m, o.net.max_depth_m));
    terms =
        robodepth_loss(depths, v.target, v.source, v.K, v.T, o.loss, v.fov, v.fov, v.pixel_weight);
  }
  const RoboDepthLossTerms mine = rank_loss(r, terms, v.views, global_views);
  r.opt.zero_grad();
  if (mine.total.defined()) mine.total.backward();
  r.pg.sum_gradients(*r.net);
  if (o.grad_clip_norm > 0)
    torch::nn::utils::clip_grad_norm_(r.net->parameters(), o.grad_clip_norm);
  r.opt.step();
  ++r.step;
  // Warm-up (TF/timm style): early on the average follows the weights closely.
  if (r.use_ema)
    ema_update(*r.ema, *r.net, std::min(o.ema_decay, (1.0 + r.step) / (10.0 + r.step)));
  std::vector<double> parts{0.0, 0.0, 0.0};
  if (mine.total.defined())
    parts = {mine.total.item<double>(), mine.reconstruction.item<double>(),
             mine.smoothness.item<double>()};
  parts = r.pg.sum(parts);
  if (!std::isfinite(parts[0]))
    throw std::runtime_error("train_robodepth: loss became non-finite at step " +
                             std::to_string(r.step));
  return {parts[0], parts[1], parts[2]};
}

// Loss terms summed over the steps since the last row of curves.csv (at most 20).
struct RunningLoss {
  double total = 0.0, reconstruction = 0.0, smoothness = 0.0;
  int n = 0;
};

void train_epoch(DepthRun& r, core::Progress& progress, int epoch) {
  const auto& o = r.o;
  r.net->train();
  if (o.freeze_batch_norm)  // normalise with the running statistics: a per-sample affine map
    for (const auto& m : r.net->modules())
      if (auto* bn = m->as<torch::nn::BatchNorm2d>()) bn->eval();
  double lr = o.learning_rate;
  if (o.lr_step_epochs > 0) lr *= std::pow(o.lr_gamma, epoch / o.lr_step_epochs);
  for (auto& g : r.opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  const std::vector<int> order = epoch_order(r);
  RunningLoss sum;
  const int global_batch = o.batch_size * r.pg.world_size();
  for (int st = 0; st < r.pairs.steps_per_epoch; ++st) {
    // The step's global batch of pairs [g0, g1) of the epoch's order; this rank's share of it.
    const int g0 = st * global_batch, g1 = std::min(r.pairs.per_epoch, g0 + global_batch);
    const Share mine = rank_share(g1 - g0, r.pg.rank(), r.pg.world_size());
    const auto terms =
        train_step(r, make_views(r, order, g0 + mine.begin, g0 + mine.end, epoch), 2 * (g1 - g0));
    sum.total += terms.total;
    sum.reconstruction += terms.reconstruction;
    sum.smoothness += terms.smoothness;
    ++sum.n;
    if (sum.n == 20 || st + 1 == r.pairs.steps_per_epoch) {
      r.curves.train.push_back({double(epoch + 1), double(r.step), sum.total / sum.n,
                                sum.reconstruction / sum.n, sum.smoothness / sum.n, lr,
                                r.elapsed()});
      r.res.final_loss = sum.total / sum.n;
      sum = RunningLoss{};
    }
    std::ostringstream extra;
    extra << "epoch " << epoch + 1 << "/" << o.epochs << " loss "
          << (sum.n > 0 ? sum.total / sum.n : r.res.final_loss);
    progress.advance(1, extra.str());
  }
  r.res.epochs_run = epoch + 1;
}

// Every val_every_epochs epochs and after the last: the validation row; the best epoch's weights
// go to best.pt.
void validate_epoch(DepthRun& r, int epoch) {
  const auto& o = r.o;
  if (r.vfiles.empty() || o.val_every_epochs <= 0 ||
      ((epoch + 1) % o.val_every_epochs != 0 && epoch + 1 != o.epochs))
    return;
  const auto v = validate_model(r.use_ema ? r.ema : r.net, r.vfiles, o);
  r.res.val_tip_abs_rel = v.tip_abs_rel;
  r.res.val_dense_abs_rel = v.dense_abs_rel;
  r.curves.val.push_back({double(epoch + 1), double(r.step), v.tip_abs_rel, v.dense_abs_rel});
  const bool better = v.tip_abs_rel >= 0 && (r.best_val < 0 || v.tip_abs_rel < r.best_val);
  if (better) {
    r.best_val = v.tip_abs_rel;
    r.best_epoch = epoch + 1;
    if (r.main) save_module_atomic(r.use_ema ? *r.ema : *r.net, r.best_path);
  }
  r.log << "\nepoch " << epoch + 1 << ": val tip AbsRel " << 100.0 * v.tip_abs_rel
        << " %, dense AbsRel " << 100.0 * v.dense_abs_rel << " % (" << v.frames << " frames)"
        << (better ? ", best so far" : "") << "\n";
}

// Curves first: a resume drops rows past the checkpoint's epoch.
void save_epoch(DepthRun& r, int epoch) {
  if (!r.main) return;
  write_curve_rows(r.curves_path, "epoch,step,loss,reconstruction,smoothness,lr,elapsed_s",
                   r.curves.train);
  write_curve_rows(r.vcurves_path, "epoch,step,val_tip_abs_rel,val_dense_abs_rel", r.curves.val);
  std::ostringstream rng_state;
  rng_state << r.rng;
  r.ckpt.save(r.ckpt_config,
              {{"epochs_done", epoch + 1},
               {"steps", r.step},
               {"train_seconds", r.elapsed()},
               {"best_val_epoch", r.best_epoch},
               {"best_val_tip_abs_rel", r.best_val},
               {"rng", rng_state.str()}},
              r.ckpt_modules, r.opt);
}

ModelCard depth_card(const DepthRun& r) {
  const auto& o = r.o;
  const auto& res = r.res;
  ModelCard card;
  card.kind = "depth";
  card.architecture = "robodepth_resnet18_style";
  card.input_height = o.height;
  card.input_width = o.width;
  card.dmin_m = o.net.min_depth_m;
  card.dmax_m = o.net.max_depth_m;
  nlohmann::json extra;
  extra["output"] = "metric z-depth [B,1,H,W] in metres from raw RGB [B,3,H,W] in [0,1]";
  extra["training"] = {{"data", r.train_files},      {"val", r.val_files},
                       {"config", options_json(o)},  {"epochs_run", res.epochs_run},
                       {"steps", res.steps},         {"train_seconds", res.train_seconds},
                       {"num_pairs", res.num_pairs}, {"torch_threads", torch::get_num_threads()}};
  extra["training"]["exported_epoch"] = res.exported_epoch;
  extra["metrics"] = {{"final_train_loss", res.final_loss},
                      {"val_tip_abs_rel", res.exported_val_tip_abs_rel},
                      {"last_epoch_val_tip_abs_rel", res.val_tip_abs_rel},
                      {"last_epoch_val_dense_abs_rel", res.val_dense_abs_rel}};
  card.extra_json = extra.dump();
  return card;
}

// Export: metric depth from raw RGB, plus the model card (SPEC §3). The last epoch's weights
// stay in checkpoint/ for resuming; the exported ones are the best validated epoch's.
void export_model(DepthRun& r) {
  auto& res = r.res;
  res.exported_epoch = res.epochs_run;
  res.exported_val_tip_abs_rel = res.val_tip_abs_rel;
  if (r.use_ema) ema_update(*r.net, *r.ema, 0.0);
  if (r.o.export_best_val && r.best_epoch > 0 && r.best_epoch != res.epochs_run) {
    load_module(*r.net, r.best_path);
    res.exported_epoch = r.best_epoch;
    res.exported_val_tip_abs_rel = r.best_val;
    r.log << "exporting epoch " << r.best_epoch << " (best validation tip AbsRel "
          << 100.0 * r.best_val << " %), not the last epoch " << res.epochs_run << "\n";
  }
  res.model_path = r.out_dir + "/robodepth.pt";
  export_depth_torchscript(r.net, r.o.height, r.o.width, res.model_path);
  write_model_card(res.model_path, depth_card(r));
  r.log << "exported " << res.model_path << " (" << core::format_duration(res.train_seconds)
        << " training)\n";
}

}  // namespace

RoboDepthTrainResult train_robodepth(const RoboDepthTrainOptions& o,
                                     const std::vector<std::string>& train_files,
                                     const std::vector<std::string>& val_files,
                                     const std::string& out_dir, std::ostream& log,
                                     const std::function<void(const RoboDepthCurves&)>& on_epoch) {
  o.validate();
  if (train_files.empty()) throw std::invalid_argument("train_robodepth: no training files");
  if (o.num_threads > 0) torch::set_num_threads(o.num_threads);
  torch::manual_seed(o.seed);
  const bool main = o.distributed.is_main();
  if (main) fs::create_directories(out_dir);
  std::ostream null_log(nullptr);  // the other ranks train silently

  DepthRun r(o, train_files, val_files, out_dir, main ? log : null_log);
  resume_or_restart(r);
  // The same starting point on every rank: rank 0's weights, and the same checkpoint resumed.
  r.pg.check_same(static_cast<double>(r.step),
                  "the step to resume from (OUT must be one shared folder for all ranks)");
  r.pg.broadcast_module(*r.net);
  if (r.use_ema) r.pg.broadcast_module(*r.ema);
  restore_curves(r);
  r.t0 = std::chrono::steady_clock::now();
  const long total_steps = static_cast<long>(r.pairs.steps_per_epoch) * (o.epochs - r.start_epoch);
  r.log << "RoboDepth: " << r.seqs.size() << " sequences, " << r.res.num_pairs << " pairs, "
        << r.pairs.per_epoch << " pairs/epoch, " << r.pairs.steps_per_epoch << " steps/epoch, "
        << o.width << "x" << o.height << ", width_mult " << o.net.width_mult;
  if (r.pg.world_size() > 1)
    r.log << ", " << r.pg.world_size() << " ranks (" << r.pg.backend() << ") x " << o.batch_size
          << " pairs per step";
  r.log << "\n";
  core::Progress progress(std::max<long>(1, total_steps), "train", "steps", r.log, 5.0);
  for (int epoch = r.start_epoch; epoch < o.epochs; ++epoch) {
    train_epoch(r, progress, epoch);
    validate_epoch(r, epoch);
    save_epoch(r, epoch);
    if (on_epoch) on_epoch(r.curves);
  }
  progress.finish();
  r.res.steps = r.step;
  r.res.train_seconds = r.elapsed();
  if (main) export_model(r);
  return r.res;
}

}  // namespace lapfov::perception
