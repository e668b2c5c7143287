#pragma once
// Hierarchical pair sampling of RoboDepth (paper §II-A.2, SPEC §7):
//   S_l = {(m, n) : 0 <= m < n < N, n - m = 2^l, m mod 2^max(l-1, 0) = 0},
//   0 <= l <= floor(log2(N - 1)),  S = union of the S_l.
#include <random>
#include <utility>
#include <vector>

namespace lapfov::data {

struct FramePair {
  int m = 0, n = 0;  ///< frame indices, m < n
  int level = 0;     ///< l, with n - m = 2^l
};

/// All pairs of S for a sequence of N frames, ordered by level then m. N < 2 gives none.
std::vector<FramePair> hierarchical_pairs(int num_frames);

/// A level-balanced random subset: `count` distinct indices into `levels` (the level of each
/// candidate pair), drawn so that every level present contributes the same number of pairs
/// until it runs out (then the others share its place), in random order. S itself is dominated
/// by the short baselines (for N = 30, 57 of its 78 pairs have n - m <= 2), which carry little
/// scale information; this keeps the long ones from being diluted when an epoch uses only part
/// of S. Throws std::invalid_argument if count is negative or exceeds levels.size().
std::vector<int> level_balanced_subset(const std::vector<int>& levels, int count,
                                       std::mt19937& rng);

}  // namespace lapfov::data
