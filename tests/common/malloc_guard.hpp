#pragma once
// Process-wide allocation counter for allocation-free proofs (Pinocchio-style malloc guard):
// malloc/calloc/realloc and operator new are interposed and counted while `g_armed` is set.
// Include in exactly one translation unit of a test executable (it defines the global
// allocation functions).
#include <atomic>
#include <cstdlib>
#include <new>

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

/// Defines TEST(Suite, TheInterpositionCountsAllocations): every binary that includes this
/// header proves its own interposition counts (an allocation-free test is only worth something
/// if the guard could have failed). Needs <gtest/gtest.h> included first.
#define LAPFOV_MALLOC_GUARD_SELF_TEST(Suite)       \
  TEST(Suite, TheInterpositionCountsAllocations) { \
    g_allocs = 0;                                  \
    g_armed = true;                                \
    void* p = std::malloc(16);                     \
    int* q = new int(3);                           \
    g_armed = false;                               \
    std::free(p);                                  \
    delete q;                                      \
    EXPECT_EQ(g_allocs.load(), 2);                 \
  }
