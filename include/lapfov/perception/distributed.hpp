#pragma once
// Data-parallel training on PyTorch's c10d (SPEC §10): a TCPStore rendezvous and a Gloo process
// group (NCCL where LibTorch has CUDA), launched with torchrun's environment variables. Both
// trainers use it the same way:
//
//   - every rank builds the same model from the same seed, then broadcast_module() copies rank
//     0's parameters and buffers to the others;
//   - each rank trains on its own disjoint share of every global batch and backpropagates its
//     share of the global loss (its local mean times local count / global count), so
//     sum_gradients() (bucketed all-reduce) leaves every rank with the global batch's gradient;
//   - sum() reduces metrics (loss sums, counts);
//   - every collective waits at most `timeout_s`: a rank that died or hangs makes the others
//     throw std::runtime_error (one line naming the collective and the timeout), never hang.
//
// With world_size 1 (no torchrun variables) nothing is created and every call is an identity.
// No LibTorch in this header: modules are passed by forward-declared type.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace torch::nn {
class Module;
}

namespace lapfov::perception {

struct DistributedOptions {
  int rank = 0, world_size = 1, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double timeout_s = 300.0;  ///< every collective (and the rendezvous) gives up after this
  /// torchrun's static rendezvous (TORCHELASTIC_USE_AGENT_STORE=True): its agent serves the
  /// store at MASTER_ADDR:MASTER_PORT, every rank is a client, and the keys live under
  /// /worker/attempt_<TORCHELASTIC_RESTART_COUNT>/ (as PyTorch's env:// rendezvous does).
  bool agent_store = false;
  int restart_count = 0;

  bool enabled() const { return world_size > 1; }
  bool is_main() const { return rank == 0; }
  void validate() const;  ///< throws std::invalid_argument naming the field

  /// torchrun's variables (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT, and
  /// TORCHELASTIC_USE_AGENT_STORE / TORCHELASTIC_RESTART_COUNT) read through
  /// `getenv` (std::getenv in the executables); none set = one process. RANK and WORLD_SIZE come
  /// together; a value that is not an integer, or a rank outside [0, WORLD_SIZE), is refused
  /// (std::invalid_argument naming the variable).
  /// timeout_s stays as given.
  void read_environment(const std::function<const char*(const char*)>& getenv);
};

/// True when this build has c10d with Gloo (libgloo-dev, USE_C10D_GLOO); without it a
/// DistributedOptions with world_size > 1 is refused.
bool distributed_available();

class ProcessGroup {
 public:
  /// world_size 1: no store, no group. Otherwise joins the TCPStore at master_addr:master_port
  /// (rank 0 serves it) and the Gloo group; throws std::runtime_error when the other ranks do not
  /// arrive within timeout_s.
  explicit ProcessGroup(const DistributedOptions& options);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const;
  int world_size() const;
  bool is_main() const { return rank() == 0; }
  const std::string& backend() const;  ///< "gloo", "nccl", or "none" (one process)

  /// Rank 0's parameters and buffers, copied into every rank's `module` in place.
  void broadcast_module(torch::nn::Module& module);
  /// Every parameter's gradient replaced by its sum over the ranks (an undefined gradient counts
  /// as zeros), in buckets of about bucket_mb MiB, all in flight together.
  void sum_gradients(torch::nn::Module& module, double bucket_mb = 25.0);
  /// Element-wise sum over the ranks.
  std::vector<double> sum(const std::vector<double>& values);
  /// Throws std::runtime_error naming `what` unless every rank passed the same `value` (e.g. the
  /// step a resumed run continues from).
  void check_same(double value, const std::string& what);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The share of a global batch of `global_count` items that `rank` of `world_size` trains on:
/// the contiguous block [begin, end) of rank * ceil(global_count / world_size) items, so the
/// ranks' shares, concatenated in rank order, are the global batch in its order.
struct Share {
  int begin = 0, end = 0;
  int size() const { return end - begin; }
};
Share rank_share(int global_count, int rank, int world_size);

/// A seed for the random draws of one sample (augmentation, mirroring) from (seed, epoch, index):
/// the draws depend on the sample, not on which rank or step trains it nor on a generator's
/// history (SplitMix64 finaliser, decorrelated over all three).
std::uint64_t sample_seed(std::uint64_t seed, std::uint64_t epoch, std::uint64_t index);

}  // namespace lapfov::perception
