#pragma once
// Suggestions for misspelt names (config keys, calibration fields, CSV columns): the candidate
// nearest to a word by edit distance, for "unknown key 'motoin' (did you mean 'motion'?)".
#include <algorithm>
#include <cctype>
#include <cstddef>
#include <string>
#include <vector>

namespace lapfov::core {

/// Levenshtein distance (insert, delete, substitute: 1 each), case-insensitive.
inline std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

/// The candidate nearest to `word` (the first of equally near ones); "" when there is none.
inline std::string closest_name(const std::string& word,
                                const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = 0;
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (best.empty() || d < best_d) {
      best = c;
      best_d = d;
    }
  }
  return best;
}

}  // namespace lapfov::core
