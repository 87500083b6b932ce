// No heap allocation (and no free) in steady state: the ring, the recycling channel and the
// notifier on one thread and across two threads, and the estimator's ThreadExecutor (pool and
// background lane), counted by a replaced global allocator.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "liod/core/clock_mapper.hpp"
#include "liod/runtime/notifier.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/runtime/spsc_ring.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/types/scan.hpp"

namespace liod::runtime {
namespace {

using test_support::AllocCounts;
using test_support::AllocCountScope;
using test_support::kAllocCountingEnabled;

constexpr std::size_t kPoints = 1000;

LidarScan make_scan() {
  LidarScan s;
  s.points.reserve(kPoints);
  return s;
}

void fill(LidarScan& s, std::int64_t seq) {
  s.points.clear();
  s.start_ns = seq;
  for (std::size_t i = 0; i < kPoints; ++i) s.points.push_back(LidarPoint{});
}

// The counter sees allocations and frees on this thread and on another one (else a broken
// replacement would pass everything below).
TEST(RuntimeAlloc, CounterSeesAllocationsOnEveryThread) {
  if (!kAllocCountingEnabled) GTEST_SKIP() << "allocation counting is off under sanitizers";
  std::thread* t = nullptr;
  AllocCounts c;
  {
    AllocCountScope scope;
    auto* v = new std::vector<int>(100);  // 2 allocations
    delete v;                             // 2 releases
    t = new std::thread([] {
      void* volatile p = std::malloc(16);
      std::free(p);
    });
    t->join();
    c = scope.stop();
  }
  delete t;
  EXPECT_GE(c.allocations, 4U);  // vector, its buffer, the thread object, the thread's malloc
  EXPECT_GE(c.releases, 3U);
}

TEST(RuntimeAlloc, RingAndChannelSteadyStateOneThread) {
  if (!kAllocCountingEnabled) GTEST_SKIP() << "allocation counting is off under sanitizers";
  SpscRing<std::uint64_t> ring(16);
  RecyclingChannel<LidarScan> ch(4, 6, make_scan);
  auto notifier = Notifier::create();
  ASSERT_TRUE(notifier.has_value());
  Notifier& n = **notifier;
  std::uint64_t popped = 0;
  auto cycle = [&](std::int64_t seq) {
    for (int k = 0; k < 20; ++k) ring.push_drop_oldest(static_cast<std::uint64_t>(k));
    std::uint64_t v = 0;
    while (ring.try_pop(v)) ++popped;
    for (int k = 0; k < 3; ++k) {  // more published than received: drops and evictions
      LidarScan s;
      if (ch.acquire(s)) {
        fill(s, seq);
        ch.publish(std::move(s));
        n.notify();
      }
    }
    LidarScan s;
    if (n.wait_for([&] { return ch.has_data(); }, std::chrono::milliseconds(100)) ==
            WaitResult::kReady &&
        ch.receive(s)) {
      ch.release(std::move(s));
    }
  };
  for (std::int64_t seq = 0; seq < 100; ++seq) cycle(seq);  // warm-up
  AllocCountScope scope;
  for (std::int64_t seq = 0; seq < 10'000; ++seq) cycle(seq);
  const AllocCounts c = scope.stop();
  EXPECT_EQ(c.allocations, 0U);
  EXPECT_EQ(c.releases, 0U);
  EXPECT_GT(popped, 10'000U);
  EXPECT_GT(ch.counters().dropped, 0U);
}

// Producer and consumer threads, started and warmed up before counting begins; the counted
// phase covers both threads' whole steady-state loops. The threads stay alive until counting
// has stopped (a finishing std::thread frees its state object).
TEST(RuntimeAlloc, ChannelSteadyStateTwoThreads) {
  if (!kAllocCountingEnabled) GTEST_SKIP() << "allocation counting is off under sanitizers";
  constexpr std::int64_t kWarmup = 1'000;
  constexpr std::int64_t kCounted = 50'000;
  RecyclingChannel<LidarScan> ch(4, 6, make_scan);
  auto notifier = Notifier::create();
  ASSERT_TRUE(notifier.has_value());
  Notifier& n = **notifier;
  // 0 warm-up, 1 warmed (producer waits), 2 counting, 3 producer done, 4 counting stopped
  std::atomic<int> phase{0};
  std::atomic<bool> producer_done{false};
  std::atomic<bool> consumer_warmed{false};
  std::atomic<bool> consumer_done{false};
  std::int64_t received = 0;

  std::thread producer([&] {
    for (std::int64_t seq = 0; seq < kWarmup + kCounted; ++seq) {
      if (seq == kWarmup) {
        phase.store(1, std::memory_order_release);
        n.notify();
        while (phase.load(std::memory_order_acquire) != 2) std::this_thread::yield();
      }
      LidarScan s;
      if (ch.acquire(s)) {
        fill(s, seq);
        ch.publish(std::move(s));
      }
      n.notify();
    }
    phase.store(3, std::memory_order_release);
    n.notify();
    producer_done.store(true, std::memory_order_release);
    while (phase.load(std::memory_order_acquire) != 4) std::this_thread::yield();
  });
  std::thread consumer([&] {
    for (;;) {
      LidarScan s;
      if (ch.receive(s)) {
        ++received;
        ch.release(std::move(s));
        continue;
      }
      const int p = phase.load(std::memory_order_acquire);
      if (p == 1) consumer_warmed.store(true, std::memory_order_release);
      if (p == 3 && !ch.has_data()) break;
      n.wait_for(
          [&] {
            const int q = phase.load(std::memory_order_acquire);
            return ch.has_data() || q == 3 || (q == 1 && !consumer_warmed.load());
          },
          std::chrono::milliseconds(50));
    }
    consumer_done.store(true, std::memory_order_release);
    while (phase.load(std::memory_order_acquire) != 4) std::this_thread::yield();
  });

  while (!consumer_warmed.load(std::memory_order_acquire)) std::this_thread::yield();
  AllocCounts c;
  {
    AllocCountScope scope;
    phase.store(2, std::memory_order_release);
    while (!consumer_done.load(std::memory_order_acquire) ||
           !producer_done.load(std::memory_order_acquire)) {
      std::this_thread::yield();
    }
    c = scope.stop();
  }
  phase.store(4, std::memory_order_release);
  producer.join();
  consumer.join();
  EXPECT_EQ(c.allocations, 0U);
  EXPECT_EQ(c.releases, 0U);
  EXPECT_GT(received, 100);  // the consumer took part (most scans are dropped: it is slower)
  const RingCounters rc = ch.counters();
  EXPECT_EQ(rc.popped + rc.dropped, rc.pushed);
}

// The device thread maps every sample's stamp: ClockMapper::map() allocates nothing after
// construction (bucket closes and refits included).
TEST(RuntimeAlloc, ClockMapperMapsWithoutAllocating) {
  if (!kAllocCountingEnabled) GTEST_SKIP() << "allocation counting is off under sanitizers";
  ClockMapperConfig cfg;
  cfg.tick_ns = 100'000.0;
  cfg.wrap_ticks = 1ULL << 32;
  auto mapper = ClockMapper::create(cfg);
  ASSERT_TRUE(mapper.has_value());
  std::uint64_t ticks = 0;
  StampNs host = 1'000'000'000;
  std::size_t placed = 0;
  AllocCountScope scope;
  for (int i = 0; i < 40'000; ++i) {  // 100 s at 400 Hz: the 64-bucket window fills and slides
    ticks += 25;
    if (i == 20'000) host += 3'000'000'000;  // a host clock step: jump and re-initialisation
    const StampNs rx = host + static_cast<StampNs>(i) * 2'500'000 + (i % 7) * 10'000;
    if (mapper->map(ticks, rx).placed()) ++placed;
  }
  const AllocCounts c = scope.stop();
  EXPECT_EQ(c.allocations, 0U);
  EXPECT_EQ(c.releases, 0U);
  EXPECT_GT(placed, 30'000U);
  EXPECT_EQ(mapper->counters().clock_jumps, 1U);
}

// The estimator's executor: parallel_for over the pool and posts to the background lane (the
// map's rebuilds) allocate nothing once the threads run.
TEST(RuntimeAlloc, ThreadExecutorSteadyState) {
  if (!kAllocCountingEnabled) GTEST_SKIP() << "allocation counting is off under sanitizers";
  struct Task final : BackgroundTask {
    void run() noexcept override { runs.fetch_add(1, std::memory_order_acq_rel); }
    std::atomic<int> runs{0};
  };
  ThreadExecutor e({.pool_threads = 2, .background_lane = true});
  std::array<std::uint64_t, 4> sums{};
  Task task;
  auto cycle = [&](int k) {
    e.parallel_for(sums.size(), [&](std::size_t i) { sums[i] += i + 1; });
    e.post(task);
    while (task.runs.load(std::memory_order_acquire) != k) std::this_thread::yield();
  };
  int k = 0;
  while (k < 100) cycle(++k);  // warm-up
  AllocCountScope scope;
  while (k < 5'100) cycle(++k);
  const AllocCounts c = scope.stop();
  EXPECT_EQ(c.allocations, 0U);
  EXPECT_EQ(c.releases, 0U);
  EXPECT_EQ(sums[3], 4U * 5'100U);
}

}  // namespace
}  // namespace liod::runtime
