#pragma once
/// @file thread_executor.hpp
/// The threads the estimator core does not own: a liod::Executor (liod/types/executor.hpp) backed
/// by a pool of threads for parallel_for and one background-lane thread for post(). The daemon
/// and liod-replay give Odometry one, sized from the odometry config (update.num_threads - 1
/// pool threads, since the caller runs chunks too; a lane when map.background_rebuild is on).
///
/// Thread-safety: every member may be called from any thread. parallel_for calls are serialised
/// (one runs at a time; a second caller waits for the first to finish), posts are queued.
/// Allocation: the threads are created by the constructor; parallel_for and post allocate
/// nothing (tests/unit/runtime/test_runtime_alloc.cpp).

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "liod/runtime/thread_role.hpp"
#include "liod/types/executor.hpp"

namespace liod::runtime {

/// Threads of a ThreadExecutor.
struct ThreadExecutorConfig {
  /// Threads besides the caller's that run parallel_for tasks (0: the caller runs them all).
  std::size_t pool_threads = 0;
  /// Start the background-lane thread (off: post() runs the task on the caller's thread, as
  /// InlineExecutor does).
  bool background_lane = true;
  /// Role every thread marks itself with (set_thread_role), e.g. kEstimator in the daemon, so
  /// the steady-state allocation test holds them to the estimator's rule.
  ThreadRole role = ThreadRole::kOther;
  const char* pool_name = "liod-worker";   ///< thread name of the pool threads (<= 15 chars)
  const char* lane_name = "liod-rebuild";  ///< thread name of the lane thread (<= 15 chars)

  /// The threads of an Odometry with update.num_threads = `residual_chunks` (a pool thread per
  /// chunk beyond the caller's) and map.background_rebuild = `background_rebuild` (a lane).
  static ThreadExecutorConfig for_estimator(int residual_chunks, bool background_rebuild,
                                            ThreadRole thread_role = ThreadRole::kOther) {
    ThreadExecutorConfig c;
    c.pool_threads = residual_chunks > 1 ? static_cast<std::size_t>(residual_chunks - 1) : 0;
    c.background_lane = background_rebuild;
    c.role = thread_role;
    return c;
  }
};

/// A liod::Executor on threads of its own (see the file comment). parallel_for hands out the
/// indices one at a time to the caller and the pool threads, each taking the next free one;
/// post() appends to a FIFO that the lane thread works off one task at a time. Not copyable or
/// movable (the threads refer to it).
class ThreadExecutor final : public Executor {
 public:
  /// Starts the threads (throws std::system_error when one cannot be started, as std::thread).
  explicit ThreadExecutor(const ThreadExecutorConfig& config);
  /// Runs the background tasks still queued, then joins every thread. No parallel_for may be
  /// running.
  ~ThreadExecutor() override;
  ThreadExecutor(const ThreadExecutor&) = delete;
  ThreadExecutor& operator=(const ThreadExecutor&) = delete;

  /// pool_threads + 1.
  std::size_t concurrency() const noexcept override;
  /// See Executor::parallel_for; with n <= 1 or no pool thread, runs everything on the caller's
  /// thread in index order.
  void parallel_for(std::size_t n, FunctionRef<void(std::size_t)> task) override;
  /// See Executor::post; without a lane thread runs `task` before returning.
  void post(BackgroundTask& task) override;

 private:
  void pool_loop();
  void lane_loop();
  /// Runs the current batch's free indices on this thread; called and returns with mutex_ held.
  void work_off(std::unique_lock<std::mutex>& lock);

  std::mutex call_mutex_;  ///< one parallel_for at a time
  // The current parallel_for batch; guarded by mutex_.
  std::mutex mutex_;
  std::condition_variable start_cv_;
  std::condition_variable done_cv_;
  std::optional<FunctionRef<void(std::size_t)>> task_;
  std::uint64_t generation_ = 0;
  std::size_t n_ = 0;
  std::size_t next_ = 0;
  std::size_t done_ = 0;
  bool stop_pool_ = false;
  std::vector<std::thread> pool_;

  // The background lane; guarded by lane_mutex_.
  std::mutex lane_mutex_;
  std::condition_variable lane_cv_;
  BackgroundQueue queue_;
  bool stop_lane_ = false;
  std::thread lane_;
};

}  // namespace liod::runtime
