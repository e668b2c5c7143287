// Proves the view generator's per-frame path allocation-free after set-up: malloc/calloc/realloc
// and operator new are interposed for this process and counted while the guard is armed (the same
// technique as tests/control/test_malloc_guard.cpp).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "lapfov/planning/view_generator.hpp"

#include "common/malloc_guard.hpp"

using namespace lapfov::planning;

LAPFOV_MALLOC_GUARD_SELF_TEST(ViewAlloc)

TEST(ViewAlloc, UpdateAndComputeTargetDoNotAllocate) {
  cv::Mat m(64, 80, CV_32FC1);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      m.at<float>(y, x) = std::exp(-(std::pow(x - 50.0, 2) + std::pow(y - 20.0, 2)) / 150.0);
  ViewGenerator gen(m, {320, 256});
  g_allocs = 0;
  g_armed = true;
  int moves = 0;
  for (int i = 0; i < 200; ++i) {
    const cv::Point2f tip(10.0f + (i * 37) % 300, 240.0f - (i * 23) % 230);
    moves += gen.update(tip).mode == ViewMode::kMove;
    gen.compute_target(tip);
  }
  g_armed = false;
  EXPECT_GT(moves, 10);  // the full rule ran under the guard
  EXPECT_EQ(g_allocs.load(), 0);
}
