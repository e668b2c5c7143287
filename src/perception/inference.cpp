#include "lapfov/perception/inference.hpp"

#include <stdexcept>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <ATen/Parallel.h>
#include <torch/torch.h>

namespace lapfov::perception {

void set_inference_threads(int n) {
  if (n < 0) throw std::invalid_argument("--threads must be >= 0 (0 = LibTorch default)");
  if (n > 0) torch::set_num_threads(n);
}

void adopt_inference_threads() {
  at::init_num_threads();
}

bool keep_inference_memory() {
#if defined(__GLIBC__)
  // Fixing either threshold also turns off glibc's own adjustment of the other, so both are set.
  // mallopt(3) documents 32 MiB as the largest mmap threshold on 64-bit; glibc 2.36 takes more.
  const bool mmap =
      mallopt(M_MMAP_THRESHOLD, 256 << 20) == 1 || mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1;
  return mmap && mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
#else
  return false;
#endif
}

}  // namespace lapfov::perception
