// limiter_randomized: the safety limiter's randomized check (tests/common/limiter_randomized.hpp)
// at any size, outside ctest. scripts/limiter_randomized.sh runs it for 10^6 ticks.
//
//   limiter_randomized [TICKS] [SEED]    exit 0: no command beyond the limits; 1: some
#include <cstdio>
#include <cstdlib>

#include "common/limiter_randomized.hpp"

int main(int argc, char** argv) {
  const long ticks = argc > 1 ? std::atol(argv[1]) : 1000000;
  const unsigned seed = argc > 2 ? static_cast<unsigned>(std::atol(argv[2])) : 2021u;
  constexpr int kPerEpisode = 500;
  if (ticks < kPerEpisode) {
    std::fprintf(stderr, "limiter_randomized: error: TICKS must be >= %d\n", kPerEpisode);
    return 2;
  }
  const lapfov::testing::LimiterCheck c =
      lapfov::testing::check_limiter_randomized(ticks / kPerEpisode, kPerEpisode, seed);
  std::printf(
      "limiter_randomized: %ld ticks (seed %u): %ld commands beyond the limits; %ld fault ticks, "
      "%ld watchdog ticks, %ld accel-exempt ticks\n",
      c.ticks, seed, c.violations, c.faults, c.watchdog, c.accel_exempt);
  if (c.violations > 0) std::printf("first: %s\n", c.first_violation.c_str());
  return c.violations > 0 ? 1 : 0;
}
