// Notifier: time-out, immediate readiness, cross-thread wake-up, stop, the pollable fd, and a
// ping-pong of many round trips that a lost wake-up would stall (seen as a time-out).
#include <gtest/gtest.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "liod/runtime/notifier.hpp"
#include "liod/runtime/spsc_ring.hpp"

namespace liod::runtime {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using std::chrono::steady_clock;

std::unique_ptr<Notifier> make_notifier() {
  auto n = Notifier::create();
  EXPECT_TRUE(n.has_value()) << n.error();
  return n ? std::move(*n) : nullptr;
}

bool fd_readable(int fd) {
  pollfd pfd{};
  pfd.fd = fd;
  pfd.events = POLLIN;
  return ::poll(&pfd, 1, 0) == 1;
}

TEST(Notifier, TimesOutWhenNothingIsReady) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  const auto t0 = steady_clock::now();
  EXPECT_EQ(n->wait_for([] { return false; }, milliseconds(30)), WaitResult::kTimeout);
  EXPECT_GE(steady_clock::now() - t0, milliseconds(30));
}

TEST(Notifier, ReturnsAtOnceWhenAlreadyReady) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  const auto t0 = steady_clock::now();
  EXPECT_EQ(n->wait_for([] { return true; }, seconds(10)), WaitResult::kReady);
  EXPECT_LT(steady_clock::now() - t0, seconds(5));
}

TEST(Notifier, WakesOnDataFromAnotherThread) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  SpscRing<int> ring(4);
  std::thread producer([&] {
    ring.try_push(42);
    n->notify();
  });
  EXPECT_EQ(n->wait_for([&] { return ring.has_data(); }, seconds(10)), WaitResult::kReady);
  producer.join();
  int v = 0;
  ASSERT_TRUE(ring.try_pop(v));
  EXPECT_EQ(v, 42);
}

TEST(Notifier, StopEndsAWaitAndEveryLaterOne) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  std::thread stopper([&] { n->request_stop(); });
  EXPECT_EQ(n->wait_for([] { return false; }, seconds(10)), WaitResult::kStopped);
  stopper.join();
  EXPECT_TRUE(n->stop_requested());
  EXPECT_EQ(n->wait_for([] { return true; }, seconds(10)), WaitResult::kStopped);
}

TEST(Notifier, FdIsReadableUntilConsumed) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  EXPECT_FALSE(fd_readable(n->fd()));
  n->notify();
  EXPECT_TRUE(fd_readable(n->fd()));
  n->consume();
  EXPECT_FALSE(fd_readable(n->fd()));
}

TEST(Notifier, RepeatedNotifiesCostOneKernelWakeUp) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  for (int i = 0; i < 100; ++i) n->notify();
  EXPECT_EQ(n->kernel_wakeups(), 1U);
  EXPECT_EQ(n->wait_for([] { return true; }, seconds(1)), WaitResult::kReady);
}

// Two threads bounce a token through two rings, each waiting on its own Notifier: every round
// trip needs two wake-ups, so a lost one would show as a time-out.
TEST(Notifier, PingPongLosesNoWakeUp) {
#if defined(__SANITIZE_THREAD__)
  constexpr int kRounds = 2'000;
#else
  constexpr int kRounds = 20'000;
#endif
  auto to_b = make_notifier();
  auto to_a = make_notifier();
  ASSERT_NE(to_a, nullptr);
  ASSERT_NE(to_b, nullptr);
  SpscRing<int> ab(2);
  SpscRing<int> ba(2);
  std::atomic<int> b_timeouts{0};
  std::thread b([&] {
    for (int i = 0; i < kRounds; ++i) {
      if (to_b->wait_for([&] { return ab.has_data(); }, seconds(5)) != WaitResult::kReady) {
        b_timeouts.fetch_add(1);
        return;
      }
      int v = 0;
      ab.try_pop(v);
      ba.try_push(v + 1);
      to_a->notify();
    }
  });
  int a_timeouts = 0;
  int value = 0;
  for (int i = 0; i < kRounds; ++i) {
    ab.try_push(int{value});
    to_b->notify();
    if (to_a->wait_for([&] { return ba.has_data(); }, seconds(5)) != WaitResult::kReady) {
      ++a_timeouts;
      break;
    }
    ba.try_pop(value);
  }
  b.join();
  EXPECT_EQ(a_timeouts, 0);
  EXPECT_EQ(b_timeouts.load(), 0);
  EXPECT_EQ(value, kRounds);
}

// The estimator's case: two device threads, each with its own ring, notify one Notifier; the
// waiter waits for "either ring has data" and must receive every item without a time-out.
TEST(Notifier, TwoProducersOneWaiter) {
#if defined(__SANITIZE_THREAD__)
  constexpr int kItems = 5'000;
#else
  constexpr int kItems = 30'000;  // mostly one kernel wake-up per item: ~10 us each
#endif
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  SpscRing<int> imu(64);
  SpscRing<int> lidar(8);
  auto produce = [&](SpscRing<int>& ring) {
    for (int i = 0; i < kItems; ++i) {
      while (!ring.try_push(int{i})) std::this_thread::yield();
      n->notify();
    }
  };
  std::thread a([&] { produce(imu); });
  std::thread b([&] { produce(lidar); });
  int got_imu = 0;
  int got_lidar = 0;
  int order_errors = 0;
  int timeouts = 0;
  while (got_imu < kItems || got_lidar < kItems) {
    int v = 0;
    bool any = false;
    while (imu.try_pop(v)) {
      order_errors += v != got_imu ? 1 : 0;
      ++got_imu;
      any = true;
    }
    while (lidar.try_pop(v)) {
      order_errors += v != got_lidar ? 1 : 0;
      ++got_lidar;
      any = true;
    }
    if (any) continue;
    if (n->wait_for([&] { return imu.has_data() || lidar.has_data(); }, seconds(5)) ==
        WaitResult::kTimeout) {
      ++timeouts;
      break;
    }
  }
  a.join();
  b.join();
  EXPECT_EQ(timeouts, 0);
  EXPECT_EQ(order_errors, 0);
  EXPECT_EQ(got_imu, kItems);
  EXPECT_EQ(got_lidar, kItems);
}

TEST(Notifier, HugeTimeOutIsSafe) {
  auto n = make_notifier();
  ASSERT_NE(n, nullptr);
  EXPECT_EQ(n->wait_for([] { return true; }, std::chrono::nanoseconds::max()), WaitResult::kReady);
}

}  // namespace
}  // namespace liod::runtime
