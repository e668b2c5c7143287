// Proves the view generator's per-frame path allocation-free after set-up: malloc/calloc/realloc
// and operator new are interposed for this process and counted while the guard is armed (the same
// technique as tests/control/test_malloc_guard.cpp).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "lapfov/planning/view_generator.hpp"

extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);
extern "C" void __libc_free(void*);

namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocs{0};
inline void count() {
  if (g_armed.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
void free(void* p) {
  __libc_free(p);
}
}

void* operator new(size_t n) {
  count();
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  __libc_free(p);
}
void operator delete[](void* p) noexcept {
  __libc_free(p);
}
void operator delete(void* p, size_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, size_t) noexcept {
  __libc_free(p);
}

using namespace lapfov::planning;

TEST(ViewAlloc, TheGuardCanFail) {
  g_allocs = 0;
  g_armed = true;
  void* p = std::malloc(16);
  g_armed = false;
  std::free(p);
  EXPECT_EQ(g_allocs.load(), 1);
}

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
