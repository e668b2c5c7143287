// perception::ProcessGroup and its helpers: torchrun's variables, the ranks' shares of a batch,
// one process as an identity, and two ranks (threads of this process) on c10d Gloo: sums,
// broadcast, summed gradients and a disagreement reported on every rank.
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "common/ranks.hpp"
#include "lapfov/perception/distributed.hpp"

namespace lapfov::perception {
namespace {

DistributedOptions from(const std::map<std::string, std::string>& env) {
  DistributedOptions o;
  o.timeout_s = 7;
  o.read_environment([&](const char* name) -> const char* {
    const auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
  return o;
}

TEST(DistributedOptions, ReadsTorchrunsVariables) {
  const auto none = from({});
  EXPECT_EQ(none.world_size, 1);
  EXPECT_FALSE(none.enabled());
  EXPECT_DOUBLE_EQ(none.timeout_s, 7);  // kept
  const auto o = from({{"RANK", "3"},
                       {"WORLD_SIZE", "4"},
                       {"LOCAL_RANK", "1"},
                       {"MASTER_ADDR", "10.0.0.1"},
                       {"MASTER_PORT", "29501"},
                       {"TORCHELASTIC_USE_AGENT_STORE", "True"},
                       {"TORCHELASTIC_RESTART_COUNT", "2"}});
  EXPECT_EQ(o.rank, 3);
  EXPECT_EQ(o.world_size, 4);
  EXPECT_EQ(o.local_rank, 1);
  EXPECT_EQ(o.master_addr, "10.0.0.1");
  EXPECT_EQ(o.master_port, 29501);
  EXPECT_TRUE(o.agent_store);
  EXPECT_EQ(o.restart_count, 2);
  EXPECT_FALSE(o.is_main());
  EXPECT_THROW(from({{"RANK", "0"}}), std::invalid_argument);
  EXPECT_THROW(from({{"RANK", "1"}, {"WORLD_SIZE", "1"}}), std::invalid_argument);
  EXPECT_THROW(from({{"RANK", "0"}, {"WORLD_SIZE", "2x"}}), std::invalid_argument);
  EXPECT_THROW(from({{"RANK", "-1"}, {"WORLD_SIZE", "2"}}), std::invalid_argument);
  EXPECT_THROW(from({{"MASTER_PORT", "0"}}), std::invalid_argument);
}

// The shares are disjoint, in rank order, cover the batch, and differ in size by at most one.
TEST(RankShare, PartitionsTheGlobalBatchInOrder) {
  for (int world = 1; world <= 4; ++world)
    for (int count = 0; count <= 9; ++count) {
      int next = 0;
      for (int r = 0; r < world; ++r) {
        const Share s = rank_share(count, r, world);
        EXPECT_EQ(s.begin, next) << count << " " << r << "/" << world;
        EXPECT_GE(s.size(), 0);
        EXPECT_LE(s.size(), (count + world - 1) / world);
        next = s.end;
      }
      EXPECT_EQ(next, count);
    }
  EXPECT_EQ(rank_share(4, 1, 2).begin, 2);  // 2 ranks x 2: the second half
}

TEST(SampleSeed, DependsOnEveryArgument) {
  const auto s = sample_seed(1, 2, 3);
  EXPECT_EQ(s, sample_seed(1, 2, 3));
  EXPECT_NE(s, sample_seed(0, 2, 3));
  EXPECT_NE(s, sample_seed(1, 3, 3));
  EXPECT_NE(s, sample_seed(1, 2, 4));
}

TEST(ProcessGroup, OneProcessIsAnIdentity) {
  ProcessGroup pg(DistributedOptions{});
  EXPECT_EQ(pg.world_size(), 1);
  EXPECT_TRUE(pg.is_main());
  EXPECT_EQ(pg.backend(), "none");
  EXPECT_EQ(pg.sum({1.5, -2.0}), (std::vector<double>{1.5, -2.0}));
  torch::nn::Linear lin(3, 2);
  lin->weight.mutable_grad() = torch::ones_like(lin->weight);
  pg.sum_gradients(*lin);
  EXPECT_TRUE(torch::equal(lin->weight.grad(), torch::ones_like(lin->weight)));
  EXPECT_NO_THROW(pg.check_same(5, "anything"));
}

// Runs `body(rank, group)` on two ranks, threads of this process, and rethrows the first error.
void two_ranks(double timeout_s, const std::function<void(int, ProcessGroup&)>& body) {
  const int port = lapfov::testing::free_port();
  std::vector<std::exception_ptr> errors(2);
  std::vector<std::thread> ts;
  for (int r = 0; r < 2; ++r)
    ts.emplace_back([&, r] {
      try {
        DistributedOptions o;
        o.rank = r;
        o.world_size = 2;
        o.master_port = port;
        o.timeout_s = timeout_s;
        ProcessGroup pg(o);
        body(r, pg);
      } catch (...) {
        errors[r] = std::current_exception();
      }
    });
  for (auto& t : ts) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

#define SKIP_WITHOUT_C10D()                                                             \
  if (!distributed_available())                                                         \
  GTEST_SKIP() << "this build has no c10d Gloo (install libgloo-dev and reconfigure): " \
                  "data-parallel training is not tested"

TEST(ProcessGroup, TwoRanksSumBroadcastAndSumGradients) {
  SKIP_WITHOUT_C10D();
  two_ranks(30, [](int r, ProcessGroup& pg) {
    EXPECT_EQ(pg.backend(), "gloo");
    EXPECT_EQ(pg.sum({1.0 + r, 10.0 * r}), (std::vector<double>{3.0, 10.0}));
    torch::manual_seed(static_cast<uint64_t>(r));  // different weights on each rank
    torch::nn::Sequential net(torch::nn::Linear(4, 3), torch::nn::BatchNorm1d(3));
    pg.broadcast_module(*net);
    // rank 0's weights everywhere: their sum is twice rank 0's
    const auto w = net->parameters()[0].detach().clone();
    EXPECT_EQ(pg.sum({w.sum().item<double>()})[0], 2.0 * w.sum().item<double>());
    // gradients: rank r holds r + 1 everywhere, rank 1 leaves one undefined (zeros)
    for (auto& p : net->parameters()) p.mutable_grad() = torch::full_like(p, 1.0 + r);
    if (r == 1) net->parameters()[1].mutable_grad() = torch::Tensor();
    pg.sum_gradients(*net, 1e-5);  // tiny buckets: one per tensor
    const auto ps = net->parameters();
    EXPECT_TRUE(torch::allclose(ps[0].grad(), torch::full_like(ps[0], 3.0)));
    EXPECT_TRUE(torch::allclose(ps[1].grad(), torch::full_like(ps[1], 1.0)));
    EXPECT_NO_THROW(pg.check_same(7, "a value"));
  });
}

TEST(ProcessGroup, DisagreementIsReportedOnEveryRank) {
  SKIP_WITHOUT_C10D();
  int failures = 0;
  std::mutex m;
  two_ranks(30, [&](int r, ProcessGroup& pg) {
    try {
      pg.check_same(r, "the step");
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("the ranks disagree on the step"), std::string::npos)
          << e.what();
      std::lock_guard<std::mutex> lock(m);
      ++failures;
    }
  });
  EXPECT_EQ(failures, 2);
}

// A rank that never arrives: the other gives up after the timeout with one line.
TEST(ProcessGroup, AMissingRankTimesOut) {
  SKIP_WITHOUT_C10D();
  DistributedOptions o;
  o.world_size = 2;
  o.master_port = lapfov::testing::free_port();
  o.timeout_s = 2;
  try {
    ProcessGroup pg(o);
    FAIL() << "joined a group of 2 alone";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("rank 0 of 2: joining the process group"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace lapfov::perception
