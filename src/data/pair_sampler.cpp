#include "lapfov/data/pair_sampler.hpp"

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

}  // namespace lapfov::data
