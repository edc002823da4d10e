// The console's lock-free hand-offs (console/handoff.hpp) under a real concurrent writer and
// reader: a reader of the seqlock never sees a torn value (each value's fields agree with each
// other) and never goes back in time; the ring hands every item over once, in order, and refuses
// a push when full.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "rehab/console/handoff.hpp"

namespace rehab::console {
namespace {

struct Sample {
  uint64_t n = 0;
  double twice = 0.0;
  double values[13] = {};  ///< n + i each: a torn copy mixes two n
};

TEST(SeqLock, AReaderNeverSeesATornOrOlderValue) {
  SeqLock<Sample> lock;
  Sample first;  // n = 0, consistent: the console publishes before any reader starts
  for (int i = 0; i < 13; ++i) first.values[i] = i;
  lock.store(first);
  std::atomic<bool> done{false};
  constexpr uint64_t kWrites = 200000;
  std::thread writer([&] {
    Sample s;
    for (uint64_t n = 1; n <= kWrites; ++n) {
      s.n = n;
      s.twice = 2.0 * static_cast<double>(n);
      for (int i = 0; i < 13; ++i) s.values[i] = static_cast<double>(n + i);
      lock.store(s);
    }
    done = true;
  });
  uint64_t last = 0, reads = 0, torn = 0, backwards = 0;
  while (!done.load() || reads < 1000) {
    const Sample s = lock.load();
    ++reads;
    bool ok = s.twice == 2.0 * static_cast<double>(s.n);
    for (int i = 0; i < 13; ++i) ok = ok && s.values[i] == static_cast<double>(s.n + i);
    torn += ok ? 0 : 1;
    backwards += s.n < last ? 1 : 0;
    last = s.n;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(lock.load().n, kWrites);
}

TEST(SpscRing, EveryItemArrivesOnceInOrderAndAFullRingRefuses) {
  SpscRing<uint64_t, 8> ring;
  for (uint64_t i = 0; i < 8; ++i) EXPECT_TRUE(ring.push(i));
  EXPECT_FALSE(ring.push(99));  // full: nothing written
  uint64_t v = 0;
  for (uint64_t i = 0; i < 8; ++i) {
    ASSERT_TRUE(ring.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.pop(v));

  constexpr uint64_t kItems = 200000;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kItems;)
      if (ring.push(i)) ++i;
  });
  uint64_t expected = 0, out_of_order = 0;
  while (expected < kItems) {
    if (!ring.pop(v)) continue;
    out_of_order += v == expected ? 0 : 1;
    ++expected;
  }
  producer.join();
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_FALSE(ring.pop(v));
}

}  // namespace
}  // namespace rehab::console
