#include "lapfov/data/pair_sampler.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>
#include <string>

namespace lapfov::data {

std::vector<FramePair> hierarchical_pairs(int N) {
  std::vector<FramePair> pairs;
  if (N < 2) return pairs;
  int max_level = 0;
  while ((1 << (max_level + 1)) <= N - 1) ++max_level;  // floor(log2(N - 1))
  for (int l = 0; l <= max_level; ++l) {
    const int step = 1 << l;
    // Start frames are aligned to 2^(l-1) (every frame at level 0): dense at fine levels and
    // sparser, but still overlapping, at coarse levels.
    const int stride = 1 << (l > 0 ? l - 1 : 0);
    for (int m = 0; m + step < N; m += stride) pairs.push_back({m, m + step, l});
  }
  return pairs;
}

std::vector<int> level_balanced_subset(const std::vector<int>& levels, int count,
                                       std::mt19937& rng) {
  if (count < 0 || count > static_cast<int>(levels.size()))
    throw std::invalid_argument("level_balanced_subset: count " + std::to_string(count) +
                                " outside [0, " + std::to_string(levels.size()) + "]");
  std::map<int, std::vector<int>> by_level;
  for (int i = 0; i < static_cast<int>(levels.size()); ++i) by_level[levels[i]].push_back(i);
  std::vector<std::vector<int>> buckets;
  for (auto& [level, idx] : by_level) {
    std::shuffle(idx.begin(), idx.end(), rng);
    buckets.push_back(std::move(idx));
  }
  // Round robin over the levels, one pair from each non-empty level per round; the last round
  // (where fewer than one per level are still wanted) takes its levels in random order.
  std::vector<int> out;
  out.reserve(count);
  std::vector<size_t> next(buckets.size(), 0);
  std::vector<int> round(buckets.size());
  while (static_cast<int>(out.size()) < count) {
    round.clear();
    for (size_t b = 0; b < buckets.size(); ++b)
      if (next[b] < buckets[b].size()) round.push_back(static_cast<int>(b));
    std::shuffle(round.begin(), round.end(), rng);
    for (int b : round) {
      if (static_cast<int>(out.size()) == count) break;
      out.push_back(buckets[b][next[b]++]);
    }
  }
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}

}  // namespace lapfov::data
