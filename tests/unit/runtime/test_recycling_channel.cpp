// RecyclingChannel: objects circulate (no object made or lost after construction), the newest
// data wins when the consumer falls behind, and a two-thread run hands LidarScans over intact.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <set>
#include <thread>

#include "liod/runtime/notifier.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/types/scan.hpp"

namespace liod::runtime {
namespace {

constexpr std::size_t kPoints = 256;

LidarScan make_scan() {
  LidarScan s;
  s.points.reserve(kPoints);
  return s;
}

void fill(LidarScan& s, std::int64_t seq) {
  s.points.clear();
  s.start_ns = seq;
  s.end_ns = seq + 1;
  for (std::size_t i = 0; i < kPoints; ++i) {
    LidarPoint p;
    p.x = static_cast<float>(seq % 1000);
    p.offset_ns = static_cast<std::uint32_t>(i);
    s.points.push_back(p);
  }
}

bool intact(const LidarScan& s) {
  if (s.points.size() != kPoints || s.end_ns != s.start_ns + 1) return false;
  for (std::size_t i = 0; i < kPoints; ++i) {
    if (s.points[i].x != static_cast<float>(s.start_ns % 1000) || s.points[i].offset_ns != i) {
      return false;
    }
  }
  return true;
}

TEST(RecyclingChannel, ObjectsCirculateWithoutNewBuffers) {
  RecyclingChannel<LidarScan> ch(4, 6, make_scan);
  EXPECT_EQ(ch.objects(), 6U);
  std::set<const LidarPoint*> buffers;
  std::int64_t seq = 0;
  // Uneven producer/consumer rates, single-threaded: 3 published, 1 or 2 taken per round.
  for (int round = 0; round < 500; ++round) {
    for (int k = 0; k < 3; ++k) {
      LidarScan s;
      ASSERT_TRUE(ch.acquire(s)) << "round " << round;
      ASSERT_GE(s.points.capacity(), kPoints);
      fill(s, seq++);
      buffers.insert(s.points.data());
      ch.publish(std::move(s));
    }
    for (int k = 0; k < 1 + round % 2; ++k) {
      LidarScan s;
      if (!ch.receive(s)) break;
      EXPECT_TRUE(intact(s));
      ch.release(std::move(s));
    }
  }
  // Only the six buffers made at construction were ever filled.
  EXPECT_LE(buffers.size(), 6U);
  const RingCounters c = ch.counters();
  EXPECT_EQ(c.pushed, static_cast<std::uint64_t>(seq));
  EXPECT_GT(c.dropped, 0U);
  // What is still in the channel accounts for the rest: pushed = popped + dropped + waiting.
  std::uint64_t waiting = 0;
  LidarScan s;
  while (ch.receive(s)) {
    EXPECT_TRUE(intact(s));
    ++waiting;
    ch.release(std::move(s));
  }
  EXPECT_EQ(c.pushed, c.popped + c.dropped + waiting);
  EXPECT_EQ(ch.return_counters().rejected, 0U);
}

TEST(RecyclingChannel, NewestWinsWhenTheConsumerIsAway) {
  RecyclingChannel<LidarScan> ch(4, 6, make_scan);
  for (std::int64_t seq = 0; seq < 10; ++seq) {
    LidarScan s;
    ASSERT_TRUE(ch.acquire(s));  // after 6 acquisitions: the producer's stash or an eviction
    fill(s, seq);
    ch.publish(std::move(s));
  }
  std::vector<std::int64_t> got;
  LidarScan s;
  while (ch.receive(s)) {
    EXPECT_TRUE(intact(s));
    got.push_back(s.start_ns);
    ch.release(std::move(s));
  }
  EXPECT_EQ(got, (std::vector<std::int64_t>{6, 7, 8, 9}));
  EXPECT_EQ(ch.counters().dropped, 6U);
}

TEST(RecyclingChannel, AcquireFailsOnlyWhenTheConsumerHoldsEverything) {
  RecyclingChannel<LidarScan> ch(2, 2, make_scan);
  LidarScan a;
  LidarScan b;
  ASSERT_TRUE(ch.acquire(a));
  ch.publish(std::move(a));
  ASSERT_TRUE(ch.acquire(b));
  ch.publish(std::move(b));
  LidarScan held1;
  LidarScan held2;
  ASSERT_TRUE(ch.receive(held1));
  ASSERT_TRUE(ch.receive(held2));
  LidarScan c;
  EXPECT_FALSE(ch.acquire(c));
  ch.release(std::move(held1));
  EXPECT_TRUE(ch.acquire(c));
}

// Producer fills scans as fast as it can; the consumer verifies every received scan's content
// (a buffer shared by both threads would show as a torn scan) and the order.
TEST(RecyclingChannel, TwoThreadsHandOverIntactScans) {
#if defined(__SANITIZE_THREAD__)
  constexpr std::int64_t kScans = 5'000;
#else
  constexpr std::int64_t kScans = 50'000;
#endif
  RecyclingChannel<LidarScan> ch(4, 6, make_scan);
  auto notifier = Notifier::create();
  ASSERT_TRUE(notifier.has_value());
  Notifier& n = **notifier;
  std::atomic<bool> done{false};
  std::int64_t no_buffer = 0;
  std::thread producer([&] {
    for (std::int64_t seq = 0; seq < kScans; ++seq) {
      LidarScan s;
      if (!ch.acquire(s)) {
        ++no_buffer;
        continue;
      }
      fill(s, seq);
      ch.publish(std::move(s));
      n.notify();
    }
    done.store(true, std::memory_order_release);
    n.notify();
  });
  std::int64_t received = 0;
  std::int64_t torn = 0;
  std::int64_t reordered = 0;
  std::int64_t last = -1;
  for (;;) {
    LidarScan s;
    if (ch.receive(s)) {
      if (!intact(s)) ++torn;
      if (s.start_ns <= last) ++reordered;
      last = s.start_ns;
      ++received;
      ch.release(std::move(s));
      continue;
    }
    if (done.load(std::memory_order_acquire) && !ch.has_data()) break;
    n.wait_for([&] { return ch.has_data() || done.load(std::memory_order_acquire); },
               std::chrono::seconds(5));
  }
  producer.join();
  EXPECT_EQ(torn, 0);
  EXPECT_EQ(reordered, 0);
  EXPECT_EQ(no_buffer, 0);  // 6 objects, capacity 4: the producer always finds one
  const RingCounters c = ch.counters();
  EXPECT_EQ(static_cast<std::int64_t>(c.pushed), kScans);
  EXPECT_EQ(static_cast<std::int64_t>(c.popped), received);
  EXPECT_EQ(c.popped + c.dropped, c.pushed);
}

}  // namespace
}  // namespace liod::runtime
