#include <gtest/gtest.h>

#include <thread>

#include "core/clock.hpp"
#include "core/rate_loop.hpp"
#include "core/spsc_ring.hpp"
#include "core/units.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::core {
namespace {

TEST(RateLoop, HoldsDeadlinesOnSimulatedClock) {
  SimClock clock(1'000);
  RateLoop loop(clock, 5 * kNsPerMs);
  loop.start();
  int64_t first = loop.wait_next();
  for (int k = 1; k <= 200; ++k) {
    const int64_t deadline = loop.wait_next();
    EXPECT_EQ(deadline, first + k * 5 * kNsPerMs);  // absolute: no drift
    clock.advance_ns(kNsPerMs);                     // 1 ms of work
  }
  EXPECT_EQ(loop.stats().overruns, 0);
  EXPECT_EQ(loop.stats().jitter_ns.max(), 0.0);
}

TEST(RateLoop, CountsInjectedOverrunOnSimulatedClock) {
  SimClock clock;
  RateLoop loop(clock, 5 * kNsPerMs);
  loop.start();
  for (int k = 0; k < 50; ++k) {
    loop.wait_next();
    clock.advance_ns(k == 20 ? 12 * kNsPerMs : kNsPerMs);  // one cycle takes 12 ms
  }
  EXPECT_EQ(loop.stats().overruns, 1);
  // Work from t=100 ms to 112 ms: the 105 ms slot is lost, the 110 ms cycle runs 2 ms late.
  EXPECT_EQ(loop.stats().missed_slots, 1);
  EXPECT_EQ(loop.stats().jitter_ns.max(), 2.0 * kNsPerMs);
  EXPECT_EQ(loop.next_deadline_ns() % (5 * kNsPerMs), 0);  // stays on the grid
}

TEST(RateLoop, HoldsDeadlineOnSteadyClockAndCountsOverrun) {
  SteadyClock clock;
  const int64_t period = 2 * kNsPerMs;
  RateLoop loop(clock, period);
  loop.start();
  const int64_t t0 = loop.wait_next();
  constexpr int kCycles = 150;  // 0.3 s
  int64_t last = t0;
  for (int k = 1; k <= kCycles; ++k) {
    last = loop.wait_next();
    if (k == 100) {
      // Inject an overrun: busy for 3 periods.
      const int64_t until = clock.now_ns() + 3 * period;
      while (clock.now_ns() < until) {
      }
    }
  }
  const auto& s = loop.stats();
  EXPECT_GE(s.overruns, 1);
  EXPECT_GE(s.missed_slots, 2);
  // Deadlines stay absolute: the last one is on the grid of t0.
  EXPECT_EQ((last - t0) % period, 0);
  // On a shared machine we only require that the loop woke after each deadline (never early)
  // and did not drift: the number of slots spanned equals cycles + missed slots.
  EXPECT_GE(s.jitter_ns.min(), 0.0);
  EXPECT_EQ((last - t0) / period, kCycles + s.missed_slots);
}

TEST(SpscRing, FifoOrderDropsWhenFullAndNoAllocation) {
  SpscRing<int, 8> ring;
  test::AllocGuard guard;
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(ring.try_push(i));
  EXPECT_FALSE(ring.try_push(99));
  EXPECT_EQ(ring.dropped(), 1U);
  int v = -1;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(ring.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.try_pop(v));
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(SpscRing, ConcurrentProducerConsumerKeepsEverySample) {
  SpscRing<uint64_t, 1024> ring;
  constexpr uint64_t kCount = 200'000;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kCount; ++i) {
      while (!ring.try_push(i)) std::this_thread::yield();
    }
  });
  uint64_t expected = 0;
  uint64_t v = 0;
  while (expected < kCount) {
    if (ring.try_pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_TRUE(ring.empty());
}

TEST(AllocGuard, DetectsAnAllocation) {
  test::AllocGuard guard;
  auto* p = new int(3);
  delete p;
  EXPECT_GE(guard.allocations(), 1);
}

}  // namespace
}  // namespace openmaster::core
