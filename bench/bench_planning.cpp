// View generator per-frame cost at the camera size 320x256 (SPEC §10: <= 0.5 ms).
// ViewGenerator::compute_target (reward image + exact Q0.95 by bucket selection + nearest
// candidate, preallocated buffers) is timed against the obvious implementation of the same rule
// (reward image into a fresh vector, std::sort for the percentile: reference_target), and against
// std::nth_element on a copy, measured in the same run. All three agree on the target (checked
// before timing). The tip moves along a path that leaves the preferred region so every call runs
// the full rule; BM_Update is criterion 1 + rule as deploy calls it.
// Run: build*/bin/bench_planning --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "lapfov/planning/view_generator.hpp"

using namespace lapfov::planning;

namespace {

const cv::Size kCam(320, 256);

cv::Mat make_heatmap() {
  cv::Mat m(kCam, CV_32FC1);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      m.at<float>(y, x) =
          std::exp(-(std::pow(x - 170.0, 2) / 1800 + std::pow(y - 110.0, 2) / 1200)) +
          0.5f * std::exp(-(std::pow(x - 80.0, 2) + std::pow(y - 190.0, 2)) / 900);
  return m;
}

cv::Point2f tip_at(int i) {
  return {20.0f + static_cast<float>((i * 37) % 280), 230.0f - static_cast<float>((i * 23) % 210)};
}

// nth_element variant: the alternative a careful engineer writes next.
TargetResult nth_element_target(const cv::Mat& dm, const cv::Point2f& tip,
                                const ViewGeneratorOptions& o, std::vector<float>& r,
                                std::vector<float>& tmp) {
  const float scale = static_cast<float>(o.w2 / std::hypot(dm.cols, dm.rows));
  for (int y = 0; y < dm.rows; ++y)
    for (int x = 0; x < dm.cols; ++x)
      r[static_cast<size_t>(y) * dm.cols + x] =
          static_cast<float>(o.w1) * dm.at<float>(y, x) +
          scale * std::sqrt((x - tip.x) * (x - tip.x) + (y - tip.y) * (y - tip.y));
  tmp = r;
  const double pos = o.quantile * (tmp.size() - 1);
  const size_t k = static_cast<size_t>(pos);
  std::nth_element(tmp.begin(), tmp.begin() + k, tmp.end());
  const float lo = tmp[k];
  const float hi = *std::min_element(tmp.begin() + k + 1, tmp.end());
  TargetResult out;
  out.reward_quantile = static_cast<float>(lo + (pos - k) * (hi - lo));
  float best = 1e30f;
  for (int y = 0; y < dm.rows; ++y)
    for (int x = 0; x < dm.cols; ++x) {
      const float ri = r[static_cast<size_t>(y) * dm.cols + x];
      if (!(ri > out.reward_quantile)) continue;
      const float d2 = (x - tip.x) * (x - tip.x) + (y - tip.y) * (y - tip.y);
      if (d2 < best) {
        best = d2;
        out.target_px = {x, y};
      }
    }
  return out;
}

void check_agreement() {
  ViewGeneratorOptions o;
  ViewGenerator gen(make_heatmap(), kCam, o);
  std::vector<float> r(gen.heatmap().total()), tmp;
  for (int i = 0; i < 50; ++i) {
    const cv::Point2f tip = tip_at(i);
    const TargetResult a = gen.compute_target(tip);
    const TargetResult b = reference_target(gen.heatmap(), tip, o);
    const TargetResult c = nth_element_target(gen.heatmap(), tip, o, r, tmp);
    if (a.target_px != b.target_px || a.target_px != c.target_px) {
      std::fprintf(stderr, "bench_planning: implementations disagree at tip %d\n", i);
      std::exit(1);
    }
  }
}

void BM_ComputeTarget_Bucket(benchmark::State& st) {
  ViewGenerator gen(make_heatmap(), kCam);
  int i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(gen.compute_target(tip_at(i++)));
}
BENCHMARK(BM_ComputeTarget_Bucket)->Unit(benchmark::kMicrosecond);

void BM_ComputeTarget_NaiveSort(benchmark::State& st) {
  ViewGenerator gen(make_heatmap(), kCam);
  const ViewGeneratorOptions o;
  int i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(reference_target(gen.heatmap(), tip_at(i++), o));
}
BENCHMARK(BM_ComputeTarget_NaiveSort)->Unit(benchmark::kMicrosecond);

void BM_ComputeTarget_NthElement(benchmark::State& st) {
  ViewGenerator gen(make_heatmap(), kCam);
  const ViewGeneratorOptions o;
  std::vector<float> r(gen.heatmap().total()), tmp(r.size());
  int i = 0;
  for (auto _ : st)
    benchmark::DoNotOptimize(nth_element_target(gen.heatmap(), tip_at(i++), o, r, tmp));
}
BENCHMARK(BM_ComputeTarget_NthElement)->Unit(benchmark::kMicrosecond);

// Worst case for update(): the tip jumps out of the region every frame, so the rule always runs.
void BM_Update_AlwaysMoving(benchmark::State& st) {
  ViewGeneratorOptions o;
  o.hysteresis_diag = 0.0;
  o.arrive_diag = 0.0;
  ViewGenerator gen(make_heatmap(), kCam, o);
  int i = 0;
  for (auto _ : st) {
    gen.reset();
    benchmark::DoNotOptimize(gen.update(tip_at(i++)));
  }
}
BENCHMARK(BM_Update_AlwaysMoving)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  check_agreement();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
