#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include "lapfov/robot/latest_value.hpp"

using lapfov::robot::LatestValue;

namespace {
// A value whose fields must always agree: a torn read would show up as a mismatch.
struct Sample {
  std::uint64_t seq = 0;
  double a = 0, b = 0, c = 0;
  double pad[12] = {};
};
}  // namespace

TEST(LatestValue, ReadReturnsOnlyNewValuesAndTheNewestOne) {
  LatestValue<Sample> buf;
  Sample out;
  out.seq = 99;
  EXPECT_FALSE(buf.read(out));
  EXPECT_EQ(out.seq, 99u);
  for (std::uint64_t i = 1; i <= 5; ++i) {
    Sample s;
    s.seq = i;
    buf.write(s);
  }
  ASSERT_TRUE(buf.read(out));
  EXPECT_EQ(out.seq, 5u);  // the latest, the older ones are overwritten
  EXPECT_FALSE(buf.read(out));
  EXPECT_EQ(out.seq, 5u);
  Sample s;
  s.seq = 6;
  buf.write(s);
  ASSERT_TRUE(buf.read(out));
  EXPECT_EQ(out.seq, 6u);
}

TEST(LatestValue, ConcurrentWriterAndReaderNeverSeeATornOrOlderValue) {
  LatestValue<Sample> buf;
  constexpr std::uint64_t kN = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kN; ++i) {
      Sample s;
      s.seq = i;
      s.a = static_cast<double>(i);
      s.b = 2.0 * i;
      s.c = -3.0 * i;
      for (double& p : s.pad) p = static_cast<double>(i);
      buf.write(s);
    }
    done = true;
  });
  std::uint64_t last = 0, reads = 0, torn = 0, backwards = 0;
  Sample s;
  for (;;) {
    const bool finished = done.load();  // read before the buffer: the last write is seen below
    if (!buf.read(s)) {
      if (finished) break;
      continue;
    }
    ++reads;
    const double i = static_cast<double>(s.seq);
    bool ok = s.a == i && s.b == 2 * i && s.c == -3 * i;
    for (double p : s.pad) ok = ok && p == i;
    torn += !ok;
    backwards += s.seq <= last;
    last = s.seq;
  }
  writer.join();
  EXPECT_GT(reads, 0u);
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kN);  // the final value is always delivered
}
