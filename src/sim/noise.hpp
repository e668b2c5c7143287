#pragma once
// Procedural texture helpers (private to sim): value-noise octaves via bicubic upsampling of
// random grids, deterministic for a given RNG state.
#include <random>

#include <opencv2/core.hpp>

namespace lapfov::sim::detail {

/// Fractal value noise in [0, 1] (approximately), `size` x `size`, coarsest grid `cells`.
cv::Mat fbm(int size, int cells, int octaves, double persistence, std::mt19937_64& rng);

/// Ridged variant (1 - |2n - 1|) for vein-like structures.
cv::Mat ridged(int size, int cells, int octaves, std::mt19937_64& rng);

/// Draws branching vessel random walks into a CV_32F mask in [0, 1].
void draw_vessels(cv::Mat& mask, int count, double thickness_px, std::mt19937_64& rng);

}  // namespace lapfov::sim::detail
