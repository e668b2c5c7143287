// set_inference_threads / adopt_inference_threads against the OpenMP runtime LibTorch runs on: a
// thread of ours that will run a network (TipStep's depth thread) takes the process's count when
// it adopts it, not OpenMP's default for a new thread.
#include <gtest/gtest.h>
#include <omp.h>

#include <thread>

#include "lapfov/perception/inference.hpp"

using namespace lapfov;

TEST(InferenceThreads, AThreadOfOursAdoptsTheProcessCount) {
  int fresh_default = 0;
  std::thread([&] { fresh_default = omp_get_max_threads(); }).join();
  ASSERT_GT(fresh_default, 0);
  const int n = fresh_default + 1;  // a count no new thread has by itself
  perception::set_inference_threads(n);
  int before = 0, after = 0;
  std::thread([&] {
    before = omp_get_max_threads();
    perception::adopt_inference_threads();
    after = omp_get_max_threads();
  }).join();
  EXPECT_EQ(before, fresh_default);  // what oneDNN's kernels would have used on this thread
  EXPECT_EQ(after, n);
  EXPECT_THROW(perception::set_inference_threads(-1), std::invalid_argument);
}
