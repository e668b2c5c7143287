#include "lapfov/perception/distributed.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <torch/torch.h>

#ifdef LAPFOV_HAVE_C10D_GLOO
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif
#ifdef USE_C10D_NCCL  // a CUDA LibTorch: define it with the NCCL headers (not Debian's CPU build)
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

namespace lapfov::perception {

void DistributedOptions::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("distributed: " + m); };
  if (world_size < 1) fail("WORLD_SIZE must be >= 1, got " + std::to_string(world_size));
  if (rank < 0 || rank >= world_size)
    fail("RANK " + std::to_string(rank) +
         " is outside [0, WORLD_SIZE = " + std::to_string(world_size) + ")");
  if (local_rank < 0) fail("LOCAL_RANK must be >= 0");
  if (master_port < 1 || master_port > 65535)
    fail("MASTER_PORT must be in [1, 65535], got " + std::to_string(master_port));
  if (enabled() && master_addr.empty()) fail("MASTER_ADDR is empty");
  if (!(timeout_s > 0) || !std::isfinite(timeout_s)) fail("timeout must be > 0 s");
}

void DistributedOptions::read_environment(const std::function<const char*(const char*)>& getenv) {
  auto get = [&](const char* name) -> std::string {
    const char* v = getenv(name);
    return v ? std::string(v) : std::string();
  };
  auto integer = [&](const char* name, int fallback) {
    const std::string v = get(name);
    if (v.empty()) return fallback;
    size_t used = 0;
    int x = 0;
    try {
      x = std::stoi(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != v.size())
      throw std::invalid_argument(std::string("distributed: ") + name + "='" + v +
                                  "' is not an integer");
    return x;
  };
  DistributedOptions o;
  o.timeout_s = timeout_s;
  const bool has_rank = !get("RANK").empty(), has_world = !get("WORLD_SIZE").empty();
  if (has_rank != has_world)
    throw std::invalid_argument(
        "distributed: RANK and WORLD_SIZE must be set together (torchrun sets both)");
  o.rank = integer("RANK", 0);
  o.world_size = integer("WORLD_SIZE", 1);
  o.local_rank = integer("LOCAL_RANK", 0);
  o.master_port = integer("MASTER_PORT", o.master_port);
  if (!get("MASTER_ADDR").empty()) o.master_addr = get("MASTER_ADDR");
  o.agent_store = get("TORCHELASTIC_USE_AGENT_STORE") == "True";
  o.restart_count = integer("TORCHELASTIC_RESTART_COUNT", 0);
  o.validate();
  *this = o;
}

bool distributed_available() {
#ifdef LAPFOV_HAVE_C10D_GLOO
  return true;
#else
  return false;
#endif
}

std::uint64_t sample_seed(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  std::uint64_t z = a * 0x9E3779B97F4A7C15ull ^
                    (b + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
                    (c + 0x85EBCA77C2B2AE63ull) * 0x94D049BB133111EBull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Share rank_share(int global_count, int rank, int world_size) {
  const int per = (global_count + world_size - 1) / world_size;
  Share s;
  s.begin = std::min(global_count, rank * per);
  s.end = std::min(global_count, (rank + 1) * per);
  return s;
}

#ifdef LAPFOV_HAVE_C10D_GLOO
namespace {

// The first line of a c10d / Gloo error (c10::Error carries a backtrace after it).
std::string first_line(const std::exception& e) {
  const auto* ce = dynamic_cast<const c10::Error*>(&e);
  std::string s = ce ? ce->what_without_backtrace() : e.what();
  const auto nl = s.find('\n');
  return nl == std::string::npos ? s : s.substr(0, nl);
}

}  // namespace
#endif

struct ProcessGroup::Impl {
  DistributedOptions o;
  std::string backend = "none";
  std::chrono::milliseconds timeout{0};
  enum class Op { kSum, kMax };
  // Element-wise reduction of `values` over the ranks (an identity in one process).
  std::vector<double> reduce(std::vector<double> values, Op op, const std::string& what) const {
    if (!o.enabled() || values.empty()) return values;
#ifdef LAPFOV_HAVE_C10D_GLOO
    torch::Tensor t = torch::tensor(values, torch::kFloat64);
    std::vector<at::Tensor> one{t};
    c10d::AllreduceOptions ao;
    ao.reduceOp = op == Op::kSum ? c10d::ReduceOp::SUM : c10d::ReduceOp::MAX;
    ao.timeout = timeout;
    c10::intrusive_ptr<c10d::Work> work;
    try {
      work = pg->allreduce(one, ao);
    } catch (const std::exception& e) {
      throw failure(what, e);
    }
    wait(work, what);
    return std::vector<double>(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
#else
    (void)op;
    (void)what;
    return values;
#endif
  }
#ifdef LAPFOV_HAVE_C10D_GLOO
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroup> pg;

  // Waits for `work`; any failure (a peer gone, the timeout) becomes one line naming `what`.
  void wait(const c10::intrusive_ptr<c10d::Work>& work, const std::string& what) const {
    try {
      work->wait(timeout);
    } catch (const std::exception& e) {
      throw failure(what, e);
    }
  }
  std::runtime_error failure(const std::string& what, const std::exception& e) const {
    char t[32];
    std::snprintf(t, sizeof t, "%g", o.timeout_s);
    return std::runtime_error("distributed training: rank " + std::to_string(o.rank) + " of " +
                              std::to_string(o.world_size) + ": " + what +
                              " failed (another rank died, hung or never arrived; timeout " + t +
                              " s): " + first_line(e));
  }
#endif
};

ProcessGroup::ProcessGroup(const DistributedOptions& options) : impl_(std::make_unique<Impl>()) {
  options.validate();
  impl_->o = options;
  if (!options.enabled()) return;
#ifdef LAPFOV_HAVE_C10D_GLOO
  auto& m = *impl_;
  m.timeout = std::chrono::milliseconds(static_cast<long long>(std::ceil(options.timeout_s * 1e3)));
  const std::string where = options.master_addr + ":" + std::to_string(options.master_port);
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(options.master_port);
    so.isServer = options.rank == 0 && !options.agent_store;
    so.numWorkers = static_cast<std::size_t>(options.world_size);
    so.waitWorkers = true;  // every rank checks in; the server waits for all of them
    so.timeout = m.timeout;
    m.store = c10::make_intrusive<c10d::TCPStore>(options.master_addr, so);
    if (options.agent_store)
      m.store = c10::make_intrusive<c10d::PrefixStore>(
          "/worker/attempt_" + std::to_string(options.restart_count), m.store);
#ifdef USE_C10D_NCCL
    if (torch::cuda::is_available()) {
      auto no = c10d::ProcessGroupNCCL::Options::create();
      no->timeout = m.timeout;
      m.pg = c10::make_intrusive<c10d::ProcessGroupNCCL>(m.store, options.rank, options.world_size,
                                                         no);
      m.backend = "nccl";
    }
#endif
    if (!m.pg) {
      auto go = c10d::ProcessGroupGloo::Options::create(m.timeout);
      // On one machine (a loopback master) bind to loopback; otherwise the interface named by
      // GLOO_SOCKET_IFNAME (as in PyTorch) or the one this host's name resolves to.
      const char* ifname = std::getenv("GLOO_SOCKET_IFNAME");
      if (ifname && *ifname)
        go->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
      else if (options.master_addr == "localhost" || options.master_addr.rfind("127.", 0) == 0)
        go->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
      else
        go->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
      go->threads = 2;
      m.pg = c10::make_intrusive<c10d::ProcessGroupGloo>(m.store, options.rank, options.world_size,
                                                         go);
      m.backend = "gloo";
    }
  } catch (const std::exception& e) {
    throw m.failure("joining the process group at " + where, e);
  }
#else
  throw std::invalid_argument(
      "distributed: WORLD_SIZE " + std::to_string(options.world_size) +
      " but this build has no c10d Gloo (install libgloo-dev, scripts/install_deps.sh, and "
      "rebuild); unset RANK/WORLD_SIZE to train in one process");
#endif
}

ProcessGroup::~ProcessGroup() = default;

int ProcessGroup::rank() const {
  return impl_->o.rank;
}
int ProcessGroup::world_size() const {
  return impl_->o.world_size;
}
const std::string& ProcessGroup::backend() const {
  return impl_->backend;
}

void ProcessGroup::broadcast_module(torch::nn::Module& module) {
  if (!impl_->o.enabled()) return;
#ifdef LAPFOV_HAVE_C10D_GLOO
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> ts;
  for (const auto& p : module.parameters()) ts.push_back(p);
  for (const auto& b : module.buffers()) ts.push_back(b);
  std::vector<c10::intrusive_ptr<c10d::Work>> works;
  for (auto& t : ts) {
    std::vector<at::Tensor> one{t};
    c10d::BroadcastOptions bo;
    bo.rootRank = 0;
    bo.timeout = impl_->timeout;
    try {
      works.push_back(impl_->pg->broadcast(one, bo));
    } catch (const std::exception& e) {
      throw impl_->failure("broadcast of the initial parameters", e);
    }
  }
  for (const auto& w : works) impl_->wait(w, "broadcast of the initial parameters");
#else
  (void)module;
#endif
}

void ProcessGroup::sum_gradients(torch::nn::Module& module, double bucket_mb) {
  if (!impl_->o.enabled()) return;
#ifdef LAPFOV_HAVE_C10D_GLOO
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> params = module.parameters();
  for (auto& p : params)
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
  // Buckets of consecutive gradients (same dtype and device), flattened into one buffer each;
  // every bucket's all-reduce is in flight before the first is waited for.
  const auto cap = static_cast<int64_t>(bucket_mb * 1024 * 1024);
  struct Bucket {
    std::vector<size_t> members;
    torch::Tensor flat;
    c10::intrusive_ptr<c10d::Work> work;
  };
  std::vector<Bucket> buckets;
  int64_t bytes = 0;
  for (size_t i = 0; i < params.size(); ++i) {
    const auto& g = params[i].grad();
    const int64_t b = g.numel() * static_cast<int64_t>(g.element_size());
    const bool fits =
        !buckets.empty() && bytes + b <= cap &&
        params[buckets.back().members.front()].grad().scalar_type() == g.scalar_type() &&
        params[buckets.back().members.front()].grad().device() == g.device();
    if (!fits) {
      buckets.emplace_back();
      bytes = 0;
    }
    buckets.back().members.push_back(i);
    bytes += b;
  }
  c10d::AllreduceOptions ao;
  ao.reduceOp = c10d::ReduceOp::SUM;
  ao.timeout = impl_->timeout;
  for (auto& bk : buckets) {
    std::vector<torch::Tensor> parts;
    for (size_t i : bk.members) parts.push_back(params[i].grad().reshape({-1}));
    bk.flat = torch::cat(parts);
    std::vector<at::Tensor> one{bk.flat};
    try {
      bk.work = impl_->pg->allreduce(one, ao);
    } catch (const std::exception& e) {
      throw impl_->failure("all-reduce of the gradients", e);
    }
  }
  for (auto& bk : buckets) {
    impl_->wait(bk.work, "all-reduce of the gradients");
    int64_t off = 0;
    for (size_t i : bk.members) {
      auto& g = params[i].mutable_grad();
      g.copy_(bk.flat.narrow(0, off, g.numel()).view_as(g));
      off += g.numel();
    }
  }
#else
  (void)module;
  (void)bucket_mb;
#endif
}

std::vector<double> ProcessGroup::sum(const std::vector<double>& values) {
  return impl_->reduce(values, Impl::Op::kSum, "all-reduce of the metrics");
}

void ProcessGroup::check_same(double value, const std::string& what) {
  if (!impl_->o.enabled()) return;
  const auto mx = impl_->reduce({value, -value}, Impl::Op::kMax, "comparing " + what);
  if (mx[0] != value || -mx[1] != value)
    throw std::runtime_error("distributed training: rank " + std::to_string(rank()) + " of " +
                             std::to_string(world_size()) + ": the ranks disagree on " + what +
                             " (this rank " + std::to_string(value) + ", others between " +
                             std::to_string(-mx[1]) + " and " + std::to_string(mx[0]) + ")");
}

}  // namespace lapfov::perception
