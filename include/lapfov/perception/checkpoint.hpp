#pragma once
// Training checkpoints, one implementation for every trainer (train_segmentation,
// train_robodepth). A checkpoint is a folder:
//
//   <dir>/state.json           {"format", "generation", "config", "state"}: the commit point
//   <dir>/<generation>/*.pt    one file per module (<name>.pt), optim.pt, rng.pt
//
// save() writes the tensors of a new generation beside the current one and fsyncs them, then
// replaces state.json atomically (state.json.tmp, fsync, rename) and only then deletes the older
// generations: a crash or an exception at any point leaves the previous checkpoint loadable, and
// leftovers of an interrupted save are ignored by load() and removed by the next save().
//
// `config` holds every setting that changes the trained weights (not the device, the thread
// count or the checkpoint cadence); load() refuses a checkpoint whose config differs and names
// the first differing field. `state` is the trainer's own JSON (counters, sample-order state).
// LibTorch's CPU generator is saved and restored with the tensors.
//
//   lapfov::perception::Checkpoint ckpt(out_dir + "/checkpoint");
//   const std::vector<lapfov::perception::CheckpointModule> mods{{"model", net.get()}};
//   if (ckpt.exists()) state = ckpt.load(config, mods, optim);   // throws CheckpointMismatch
//   ...
//   ckpt.save(config, state, mods, optim);
//
// No LibTorch in this header: modules and optimizers are passed by forward-declared type.
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace torch::nn {
class Module;
}
namespace torch::optim {
class Optimizer;
}

namespace lapfov::perception {

/// A checkpoint exists but was written with a different configuration. what() names the field
/// and both values; field() is its dotted path ("augment.hflip_p", "betas[1]").
class CheckpointMismatch : public std::invalid_argument {
 public:
  CheckpointMismatch(const std::string& what, std::string field);
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// A module stored in a checkpoint as <name>.pt (name: [A-Za-z0-9_]+, not "optim" or "rng").
struct CheckpointModule {
  std::string name;
  torch::nn::Module* module = nullptr;
};

class Checkpoint {
 public:
  explicit Checkpoint(std::string dir);

  const std::string& dir() const { return dir_; }
  /// True when a committed checkpoint (state.json) is in dir().
  bool exists() const;

  /// Writes `modules`, `optim`, LibTorch's CPU generator and {config, state} as a new
  /// generation; see the file comment for the write order. Throws std::runtime_error on IO
  /// errors; the previous checkpoint stays loadable whatever is thrown.
  void save(const nlohmann::json& config, const nlohmann::json& state,
            const std::vector<CheckpointModule>& modules,
            const torch::optim::Optimizer& optim) const;

  /// Checks `config` against the stored one (CheckpointMismatch naming the first differing
  /// field), loads every module and the optimizer onto the device their parameters are on now,
  /// restores LibTorch's CPU generator, and returns the stored state.
  nlohmann::json load(const nlohmann::json& config, const std::vector<CheckpointModule>& modules,
                      torch::optim::Optimizer& optim) const;

  /// Deletes the checkpoint folder (a fresh start).
  void remove() const;

 private:
  std::string dir_;
};

/// Dotted path of the first field where `a` and `b` differ ("" when equal): object keys in
/// order, then keys only in `b`; arrays element by element ("betas[1]"), or the array itself
/// when the lengths differ.
std::string first_difference(const nlohmann::json& a, const nlohmann::json& b);

/// Writes `text` to `path` so that a reader sees the old or the new file, never a part of it:
/// path.tmp, fsync, rename. Throws std::runtime_error.
void write_file_atomic(const std::string& path, const std::string& text);

/// Saves one module's parameters and buffers (the torch::save format) to `path` the same way.
void save_module_atomic(const torch::nn::Module& module, const std::string& path);

/// Loads a file written by save_module_atomic (or torch::save) into `module`, onto the device
/// its parameters are on.
void load_module(torch::nn::Module& module, const std::string& path);

}  // namespace lapfov::perception
