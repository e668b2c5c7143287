#pragma once
// Hierarchical pair sampling of RoboDepth (paper §II-A.2, SPEC §7):
//   S_l = {(m, n) : 0 <= m < n < N, n - m = 2^l, m mod 2^max(l-1, 0) = 0},
//   0 <= l <= floor(log2(N - 1)),  S = union of the S_l.
#include <utility>
#include <vector>

namespace lapfov::data {

struct FramePair {
  int m = 0, n = 0;  ///< frame indices, m < n
  int level = 0;     ///< l, with n - m = 2^l
};

/// All pairs of S for a sequence of N frames, ordered by level then m. N < 2 gives none.
std::vector<FramePair> hierarchical_pairs(int num_frames);

}  // namespace lapfov::data
