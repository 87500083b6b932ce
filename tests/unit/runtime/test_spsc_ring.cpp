// SpscRing: single-thread semantics (FIFO, full/empty, drop-oldest, wrap-around, moved buffers)
// and a two-thread stress test with sequence checks (also run under ThreadSanitizer).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "liod/runtime/notifier.hpp"
#include "liod/runtime/spsc_ring.hpp"

namespace liod::runtime {
namespace {

#if defined(__SANITIZE_THREAD__)
constexpr std::uint64_t kStressItems = 200'000;  // TSan runs ~10x slower
#else
constexpr std::uint64_t kStressItems = 2'000'000;
#endif
constexpr int kSpinsBeforeBlocking = 512;

TEST(SpscRing, CapacityIsRoundedUpToAPowerOfTwo) {
  EXPECT_EQ(SpscRing<int>(0).capacity(), 2U);  // one slot cannot tell "full" from "free"
  EXPECT_EQ(SpscRing<int>(1).capacity(), 2U);
  EXPECT_EQ(SpscRing<int>(5).capacity(), 8U);
  EXPECT_EQ(SpscRing<int>(64).capacity(), 64U);
}

TEST(SpscRing, FifoFullAndEmpty) {
  SpscRing<int> ring(4);
  int out = -1;
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_FALSE(ring.has_data());
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(int{i}));
  EXPECT_EQ(ring.size(), 4U);
  EXPECT_TRUE(ring.has_data());
  EXPECT_FALSE(ring.try_push(99));  // full: refused, nothing dropped
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(ring.size(), 0U);
  const RingCounters c = ring.counters();
  EXPECT_EQ(c.pushed, 4U);
  EXPECT_EQ(c.popped, 4U);
  EXPECT_EQ(c.dropped, 0U);
  EXPECT_EQ(c.rejected, 1U);
}

TEST(SpscRing, DropOldestEvictsInOrderAndCounts) {
  SpscRing<int> ring(4);
  std::vector<int> evicted;
  for (int i = 0; i < 10; ++i) {
    int e = -1;
    if (ring.push_drop_oldest(int{i}, e)) evicted.push_back(e);
  }
  EXPECT_EQ(evicted, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  int out = -1;
  for (int i = 6; i < 10; ++i) {
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(ring.try_pop(out));
  const RingCounters c = ring.counters();
  EXPECT_EQ(c.pushed, 10U);
  EXPECT_EQ(c.popped, 4U);
  EXPECT_EQ(c.dropped, 6U);
}

TEST(SpscRing, EvictOldestByTheProducer) {
  SpscRing<int> ring(2);
  int out = -1;
  EXPECT_FALSE(ring.evict_oldest(out));
  ASSERT_TRUE(ring.try_push(7));
  ASSERT_TRUE(ring.try_push(8));
  ASSERT_TRUE(ring.evict_oldest(out));
  EXPECT_EQ(out, 7);
  ASSERT_TRUE(ring.try_pop(out));
  EXPECT_EQ(out, 8);
  EXPECT_EQ(ring.counters().dropped, 1U);
  EXPECT_EQ(ring.counters().popped, 1U);
}

TEST(SpscRing, SmallestRingKeepsTheNewestTwo) {
  SpscRing<int> ring(1);
  for (int i = 0; i < 5; ++i) ring.push_drop_oldest(int{i});
  int out = -1;
  ASSERT_TRUE(ring.try_pop(out));
  EXPECT_EQ(out, 3);
  ASSERT_TRUE(ring.try_pop(out));
  EXPECT_EQ(out, 4);
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(ring.counters().dropped, 3U);
}

// Positions run far past the slot count: fill levels 1..capacity, many laps, mixed with drops.
TEST(SpscRing, WrapAroundOverManyCycles) {
  SpscRing<std::uint64_t> ring(8);
  std::uint64_t next_in = 0;
  std::uint64_t next_out = 0;
  std::uint64_t dropped = 0;
  for (int cycle = 0; cycle < 10'000; ++cycle) {
    const int n = 1 + cycle % 11;  // sometimes more than the capacity: drops
    for (int i = 0; i < n; ++i) {
      std::uint64_t e = 0;
      if (ring.push_drop_oldest(std::uint64_t{next_in++}, e)) {
        ASSERT_EQ(e, next_out) << "cycle " << cycle;  // the oldest is the one evicted
        ++next_out;
        ++dropped;
      }
    }
    const int m = 1 + (cycle * 7) % 9;
    for (int i = 0; i < m; ++i) {
      std::uint64_t v = 0;
      if (!ring.try_pop(v)) break;
      ASSERT_EQ(v, next_out) << "cycle " << cycle;
      ++next_out;
    }
  }
  std::uint64_t v = 0;
  while (ring.try_pop(v)) ASSERT_EQ(v, next_out++);
  EXPECT_EQ(next_out, next_in);
  const RingCounters c = ring.counters();
  EXPECT_EQ(c.pushed, next_in);
  EXPECT_EQ(c.dropped, dropped);
  EXPECT_EQ(c.popped + c.dropped, c.pushed);
  EXPECT_GT(dropped, 0U);
}

// A type owning a vector is moved: the buffer itself travels (same data pointer), so it can be
// recycled.
TEST(SpscRing, MovesOwnedBuffers) {
  SpscRing<std::vector<int>> ring(2);
  std::vector<int> v(100, 3);
  const int* data = v.data();
  ASSERT_TRUE(ring.try_push(std::move(v)));
  std::vector<int> out;
  ASSERT_TRUE(ring.try_pop(out));
  EXPECT_EQ(out.data(), data);
  EXPECT_EQ(out.size(), 100U);

  std::vector<int> a(10, 1);
  const int* a_data = a.data();
  ring.push_drop_oldest(std::move(a));
  ring.push_drop_oldest(std::vector<int>(5, 2));
  std::vector<int> evicted;
  ASSERT_TRUE(ring.push_drop_oldest(std::vector<int>(7, 3), evicted));
  EXPECT_EQ(evicted.data(), a_data);  // the evicted element hands its buffer back
}

struct Item {
  std::uint64_t seq = 0;
  std::uint64_t check = 0;  ///< a function of seq: a torn or stale slot shows up
};

constexpr std::uint64_t check_of(std::uint64_t seq) {
  return seq * 0x9E3779B97F4A7C15ULL + 1;
}

struct StressResult {
  std::uint64_t received = 0;
  std::uint64_t received_sum = 0;
  std::uint64_t evicted = 0;
  std::uint64_t evicted_sum = 0;
  std::uint64_t order_errors = 0;
  std::uint64_t check_errors = 0;
  std::uint64_t timeouts = 0;
  RingCounters counters;
};

/// One producer pushes kStressItems sequence numbers, one consumer takes them, waiting on a
/// Notifier when the ring is empty. With `drop_oldest` the producer never waits and the
/// consumer pauses now and then until the ring is full, so that evictions race with pops.
StressResult run_stress(std::size_t capacity, bool drop_oldest) {
  SpscRing<Item> ring(capacity);
  auto notifier_or = Notifier::create();
  EXPECT_TRUE(notifier_or.has_value());
  if (!notifier_or) return {};
  Notifier& notifier = **notifier_or;
  std::atomic<bool> producer_done{false};
  StressResult r;

  std::thread producer([&] {
    for (std::uint64_t s = 0; s < kStressItems; ++s) {
      Item item{s, check_of(s)};
      if (drop_oldest) {
        Item evicted;
        if (ring.push_drop_oldest(std::move(item), evicted)) {
          ++r.evicted;
          r.evicted_sum += evicted.seq;
          if (evicted.check != check_of(evicted.seq)) ++r.check_errors;
        }
      } else {
        while (!ring.try_push(Item{item})) std::this_thread::yield();
      }
      notifier.notify();
    }
    producer_done.store(true, std::memory_order_release);
    notifier.notify();
  });

  std::uint64_t last = 0;
  bool first = true;
  for (;;) {
    Item item;
    if (ring.try_pop(item)) {
      if (!first && item.seq <= last) ++r.order_errors;
      if (!drop_oldest && !first && item.seq != last + 1) ++r.order_errors;
      if (item.check != check_of(item.seq)) ++r.check_errors;
      first = false;
      last = item.seq;
      ++r.received;
      r.received_sum += item.seq;
      if (drop_oldest && r.received % 4096 == 0) {
        // Let the producer fill the ring so that it must evict (no sleep: wait on its counter).
        const std::uint64_t target = ring.counters().pushed + capacity + 1;
        while (!producer_done.load(std::memory_order_acquire) && ring.counters().pushed < target) {
          std::this_thread::yield();
        }
      }
      continue;
    }
    if (producer_done.load(std::memory_order_acquire) && !ring.has_data()) break;
    // Spin briefly before blocking, as a low-latency consumer would (a kernel wake-up per item
    // would dominate the run time).
    bool arrived = false;
    for (int spin = 0; spin < kSpinsBeforeBlocking && !arrived; ++spin) {
      arrived = ring.has_data();
      if (!arrived && spin % 64 == 63) std::this_thread::yield();
    }
    if (arrived) continue;
    const WaitResult w = notifier.wait_for(
        [&] { return ring.has_data() || producer_done.load(std::memory_order_acquire); },
        std::chrono::seconds(5));
    if (w == WaitResult::kTimeout) ++r.timeouts;
  }
  producer.join();
  r.counters = ring.counters();
  return r;
}

constexpr std::uint64_t kStressSum = kStressItems * (kStressItems - 1) / 2;

TEST(SpscRingStress, TryPushEveryItemInOrder) {
  const StressResult r = run_stress(64, false);
  EXPECT_EQ(r.received, kStressItems);
  EXPECT_EQ(r.received_sum, kStressSum);
  EXPECT_EQ(r.order_errors, 0U);
  EXPECT_EQ(r.check_errors, 0U);
  EXPECT_EQ(r.timeouts, 0U);
  EXPECT_EQ(r.counters.dropped, 0U);
  EXPECT_EQ(r.counters.popped, kStressItems);
}

// Every item is either received (in increasing order) or handed back to the producer as evicted;
// the two sets partition 0..N-1 (count and sum).
TEST(SpscRingStress, DropOldestReceivedOrCountedAsDropped) {
  const StressResult r = run_stress(8, true);
  EXPECT_EQ(r.received + r.evicted, kStressItems);
  EXPECT_EQ(r.received_sum + r.evicted_sum, kStressSum);
  EXPECT_EQ(r.order_errors, 0U);
  EXPECT_EQ(r.check_errors, 0U);
  EXPECT_EQ(r.timeouts, 0U);
  EXPECT_EQ(r.counters.dropped, r.evicted);
  EXPECT_EQ(r.counters.popped, r.received);
  EXPECT_EQ(r.counters.pushed, kStressItems);
  EXPECT_GT(r.evicted, 0U);  // the consumer's pauses force evictions
  EXPECT_GT(r.received, 0U);
}

}  // namespace
}  // namespace liod::runtime
