// liod::Executor (liod/types/executor.hpp) on the caller's thread (InlineExecutor) and on threads
// (runtime::ThreadExecutor): parallel_for runs every index once and returns when all are done,
// chunked results are the same bits on both, the background lane runs tasks one at a time in
// post order on its own thread, and destruction runs what is queued and joins. tools/test runs
// these under ThreadSanitizer.
#include <gtest/gtest.h>
#include <pthread.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "liod/runtime/thread_executor.hpp"
#include "liod/runtime/thread_role.hpp"
#include "liod/types/executor.hpp"

namespace liod::runtime {
namespace {

using namespace std::chrono_literals;

/// Spins (yielding) until pred() or the deadline; returns pred().
template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout = 10s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return pred();
    std::this_thread::yield();
  }
  return true;
}

/// A background task that records its id into a shared log and counts its runs.
struct LogTask final : BackgroundTask {
  LogTask(int task_id, std::mutex& m, std::vector<int>& l) : id(task_id), mutex(m), log(l) {}
  void run() noexcept override {
    const std::lock_guard lock(mutex);
    log.push_back(id);
    thread = std::this_thread::get_id();
    runs.fetch_add(1);
  }
  int id;
  std::mutex& mutex;
  std::vector<int>& log;
  std::thread::id thread;  ///< guarded by mutex
  std::atomic<int> runs{0};
};

/// A background task that blocks until released.
struct GateTask final : BackgroundTask {
  void run() noexcept override {
    started.store(true);
    while (!release.load()) std::this_thread::yield();
    finished.store(true);
  }
  std::atomic<bool> started{false};
  std::atomic<bool> release{false};
  std::atomic<bool> finished{false};
};

/// Every index in [0, n) is run exactly once, whatever the pool.
void expect_each_index_once(Executor& executor) {
  for (const std::size_t n : {0U, 1U, 2U, 3U, 7U, 64U, 1000U}) {
    std::vector<std::atomic<int>> hits(n);
    executor.parallel_for(n, [&](std::size_t i) { hits[i].fetch_add(1); });
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << "n " << n << " i " << i;
  }
}

/// The point-to-plane pattern: chunk sums of doubles into per-chunk slots, added in chunk order.
double chunked_sum(Executor& executor, const std::vector<double>& values, std::size_t chunks) {
  std::vector<double> sums(chunks, 0.0);
  executor.parallel_for(chunks, [&](std::size_t c) {
    const std::size_t begin = values.size() * c / chunks;
    const std::size_t end = values.size() * (c + 1) / chunks;
    double s = 0.0;
    for (std::size_t i = begin; i < end; ++i) s += values[i];
    sums[c] = s;
  });
  double total = 0.0;
  for (const double s : sums) total += s;
  return total;
}

TEST(Executor, FunctionRefCallsTheReferencedCallable) {
  int calls = 0;
  auto add = [&calls](int k) { calls += k; };
  const FunctionRef<void(int)> ref = add;
  ref(2);
  ref(3);
  EXPECT_EQ(calls, 5);
  auto twice = [](int k) { return 2 * k; };
  EXPECT_EQ(FunctionRef<int(int)>(twice)(21), 42);
}

TEST(Executor, BackgroundQueueIsFirstInFirstOut) {
  std::mutex m;
  std::vector<int> log;
  LogTask a(1, m, log);
  LogTask b(2, m, log);
  LogTask c(3, m, log);
  BackgroundQueue q;
  EXPECT_TRUE(q.empty());
  q.push(a);
  q.push(b);
  EXPECT_EQ(q.pop(), &a);
  q.push(c);
  q.push(a);  // popped: may be queued again
  EXPECT_EQ(q.pop(), &b);
  EXPECT_EQ(q.pop(), &c);
  EXPECT_EQ(q.pop(), &a);
  EXPECT_EQ(q.pop(), nullptr);
  EXPECT_TRUE(q.empty());
}

TEST(Executor, InlineRunsEverythingOnTheCallersThreadInOrder) {
  Executor& e = inline_executor();
  EXPECT_EQ(&e, &inline_executor());
  EXPECT_EQ(e.concurrency(), 1U);
  std::vector<std::size_t> order;
  std::vector<std::thread::id> threads;
  e.parallel_for(5, [&](std::size_t i) {
    order.push_back(i);
    threads.push_back(std::this_thread::get_id());
  });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  for (const std::thread::id t : threads) EXPECT_EQ(t, std::this_thread::get_id());
  std::mutex m;
  std::vector<int> log;
  LogTask task(7, m, log);
  e.post(task);
  EXPECT_EQ(task.runs.load(), 1) << "post() runs the task before it returns";
  EXPECT_EQ(task.thread, std::this_thread::get_id());
  expect_each_index_once(e);
}

TEST(ThreadExecutor, ParallelForRunsEveryIndexOnce) {
  for (const std::size_t pool : {0U, 1U, 3U}) {
    ThreadExecutor e({.pool_threads = pool, .background_lane = false});
    EXPECT_EQ(e.concurrency(), pool + 1);
    expect_each_index_once(e);
  }
}

// Two tasks that each wait for the other to start can only finish on two threads: the pool
// thread takes part (with its role and name).
TEST(ThreadExecutor, ParallelForRunsTasksConcurrentlyOnThePool) {
  ThreadExecutor e({.pool_threads = 1,
                    .background_lane = false,
                    .role = ThreadRole::kEstimator,
                    .pool_name = "liod-test-pool"});
  std::atomic<int> started{0};
  std::atomic<bool> both{true};
  std::atomic<ThreadRole> other_role{ThreadRole::kOther};
  std::array<char, 16> other_name{};
  const std::thread::id caller = std::this_thread::get_id();
  e.parallel_for(2, [&](std::size_t) {
    started.fetch_add(1);
    if (!wait_until([&] { return started.load() == 2; })) both.store(false);
    if (std::this_thread::get_id() != caller) {
      other_role.store(thread_role());
      (void)pthread_getname_np(pthread_self(), other_name.data(), other_name.size());
    }
  });
  EXPECT_TRUE(both.load()) << "the two tasks did not run at the same time";
  EXPECT_EQ(other_role.load(), ThreadRole::kEstimator);
  EXPECT_STREQ(other_name.data(), "liod-test-pool");
}

TEST(ThreadExecutor, ChunkedResultsEqualTheInlineExecutorsBitForBit) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  std::vector<double> values(100'000);
  for (double& v : values) v = u(rng);
  ThreadExecutor threads({.pool_threads = 3, .background_lane = false});
  for (const std::size_t chunks : {1U, 2U, 4U, 7U}) {
    const double want = chunked_sum(inline_executor(), values, chunks);
    for (int rep = 0; rep < 20; ++rep) {
      const double got = chunked_sum(threads, values, chunks);
      ASSERT_EQ(std::memcmp(&got, &want, sizeof(double)), 0) << chunks << " chunks, rep " << rep;
    }
  }
}

// Serialised: two threads calling parallel_for at once both get every index once.
TEST(ThreadExecutor, ParallelForFromTwoThreadsAtOnce) {
  ThreadExecutor e({.pool_threads = 2, .background_lane = false});
  auto caller = [&e](std::atomic<bool>& ok) {
    for (int rep = 0; rep < 200; ++rep) {
      std::vector<std::atomic<int>> hits(13);
      e.parallel_for(hits.size(), [&](std::size_t i) { hits[i].fetch_add(1); });
      for (const std::atomic<int>& h : hits) {
        if (h.load() != 1) ok.store(false);
      }
    }
  };
  std::atomic<bool> ok_a{true};
  std::atomic<bool> ok_b{true};
  std::thread a(caller, std::ref(ok_a));
  std::thread b(caller, std::ref(ok_b));
  a.join();
  b.join();
  EXPECT_TRUE(ok_a.load());
  EXPECT_TRUE(ok_b.load());
}

TEST(ThreadExecutor, BackgroundLaneRunsTasksInPostOrderOnItsThread) {
  std::mutex m;
  std::vector<int> log;
  std::vector<std::unique_ptr<LogTask>> tasks;
  for (int i = 0; i < 100; ++i) tasks.push_back(std::make_unique<LogTask>(i, m, log));
  ThreadExecutor e({.pool_threads = 0, .background_lane = true, .lane_name = "liod-test-lane"});
  GateTask gate;
  e.post(gate);  // holds the lane until every task is queued
  for (const auto& t : tasks) e.post(*t);
  EXPECT_TRUE(wait_until([&] { return gate.started.load(); }));
  EXPECT_EQ(tasks.front()->runs.load(), 0);
  gate.release.store(true);
  ASSERT_TRUE(wait_until([&] { return tasks.back()->runs.load() == 1; }));
  const std::lock_guard lock(m);
  ASSERT_EQ(log.size(), tasks.size());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(log[static_cast<std::size_t>(i)], i);
  for (const auto& t : tasks) {
    EXPECT_EQ(t->runs.load(), 1);
    EXPECT_NE(t->thread, std::this_thread::get_id()) << "ran on the caller's thread";
    EXPECT_EQ(t->thread, tasks.front()->thread) << "the lane is one thread";
  }
}

// A task finished and observed may be posted again (the ikd-Tree reuses its one task).
TEST(ThreadExecutor, ATaskCanBePostedAgainAfterItRan) {
  std::mutex m;
  std::vector<int> log;
  LogTask task(1, m, log);
  ThreadExecutor e({.pool_threads = 0, .background_lane = true});
  for (int k = 1; k <= 50; ++k) {
    e.post(task);
    ASSERT_TRUE(wait_until([&] { return task.runs.load() == k; })) << k;
  }
}

TEST(ThreadExecutor, WithoutALanePostRunsTheTaskAtOnce) {
  std::mutex m;
  std::vector<int> log;
  LogTask task(1, m, log);
  ThreadExecutor e({.pool_threads = 1, .background_lane = false});
  e.post(task);
  EXPECT_EQ(task.runs.load(), 1);
  const std::lock_guard lock(m);
  EXPECT_EQ(task.thread, std::this_thread::get_id());
}

// The lane and the pool are independent: a blocked rebuild does not hold up parallel_for.
TEST(ThreadExecutor, ParallelForDoesNotWaitForTheLane) {
  ThreadExecutor e({.pool_threads = 1, .background_lane = true});
  GateTask gate;
  e.post(gate);
  EXPECT_TRUE(wait_until([&] { return gate.started.load(); }));
  expect_each_index_once(e);
  EXPECT_FALSE(gate.finished.load());
  gate.release.store(true);
  EXPECT_TRUE(wait_until([&] { return gate.finished.load(); }));
}

// Destruction runs the tasks still queued, then joins: every task has run when it returns and
// none runs later.
TEST(ThreadExecutor, DestructionRunsQueuedTasksAndJoins) {
  std::mutex m;
  std::vector<int> log;
  std::vector<std::unique_ptr<LogTask>> tasks;
  for (int i = 0; i < 20; ++i) tasks.push_back(std::make_unique<LogTask>(i, m, log));
  GateTask gate;
  std::thread releaser;
  {
    ThreadExecutor e({.pool_threads = 2, .background_lane = true});
    e.post(gate);
    for (const auto& t : tasks) e.post(*t);
    EXPECT_TRUE(wait_until([&] { return gate.started.load(); }));
    releaser = std::thread([&gate] {
      std::this_thread::sleep_for(20ms);
      gate.release.store(true);
    });
    EXPECT_EQ(tasks.front()->runs.load(), 0);
  }  // waits for the gate, then runs the 20 queued tasks
  releaser.join();
  EXPECT_TRUE(gate.finished.load());
  for (const auto& t : tasks) EXPECT_EQ(t->runs.load(), 1);
  const std::lock_guard lock(m);
  EXPECT_EQ(log.size(), tasks.size());
}

}  // namespace
}  // namespace liod::runtime
