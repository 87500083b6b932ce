#pragma once
/// @file executor.hpp
/// Where the estimator's parallel work runs. The core creates no threads: whoever owns an
/// estimator hands it an Executor, which runs
///  (a) parallel_for: the point-to-plane evaluation's chunks (PointToPlaneModel, one chunk per
///      UpdateConfig::num_threads), each on some thread, returning when all are done;
///  (b) post: the ikd-Tree's subtree rebuilds (IkdTreeConfig::background_rebuild) on a single
///      background lane, one task at a time in post order, while the caller goes on.
/// InlineExecutor (here) runs both on the caller's thread; runtime::ThreadExecutor
/// (liod/runtime/thread_executor.hpp) runs them on threads of its own.
///
/// Determinism: the core never lets an executor's scheduling reach its results. parallel_for's
/// tasks write to per-index slots that the caller combines in index order (the chunk sums are
/// added in chunk order), and a background task's result is taken at points the poster chooses
/// (with IkdTreeConfig::swap_only_on_sync, at sync_rebuild()). So an Odometry with
/// map.deterministic_rebuild gives byte-identical results on an InlineExecutor and on a
/// ThreadExecutor of any size, for the same UpdateConfig::num_threads.
///
/// Allocation: nothing here allocates. A FunctionRef is two pointers; a BackgroundTask is owned
/// by its poster and queued through a link inside it (BackgroundQueue).

#include <cstddef>
#include <functional>
#include <memory>
#include <type_traits>
#include <utility>

namespace liod {

template <class Signature>
class FunctionRef;

/// A non-owning reference to a callable with signature R(Args...): an object pointer and a call
/// thunk, no allocation, no copy of the callable. The callable must outlive every call through
/// the reference (e.g. a lambda passed straight to a function taking a FunctionRef).
/// Thread-safety: calls through copies of one reference are as safe as calls of the callable.
template <class R, class... Args>
class FunctionRef<R(Args...)> {
 public:
  /// Refers to `f` (an object: a lambda, a functor; not a plain function).
  template <class F>
  requires(!std::is_same_v<std::remove_cvref_t<F>, FunctionRef> &&
           std::is_object_v<std::remove_reference_t<F>> &&
           std::is_invocable_r_v<R, std::remove_reference_t<F>&, Args...>) FunctionRef(F&& f)
  noexcept  // NOLINT(google-explicit-constructor): a parameter type
      : object_(const_cast<void*>(static_cast<const void*>(std::addressof(f)))),
        call_(&call<std::remove_reference_t<F>>) {}

  /// Calls the referenced callable.
  R operator()(Args... args) const { return call_(object_, std::forward<Args>(args)...); }

 private:
  template <class F>
  static R call(void* object, Args... args) {
    if constexpr (std::is_void_v<R>) {
      std::invoke(*static_cast<F*>(object), std::forward<Args>(args)...);
    } else {
      return std::invoke(*static_cast<F*>(object), std::forward<Args>(args)...);
    }
  }

  void* object_;
  R (*call_)(void*, Args...);
};

/// A job for an executor's background lane, owned by the code that posts it: the executor keeps
/// a pointer only, linked into its queue through the task itself, so posting never allocates.
/// The poster learns that the job has finished from the task (run() records it, e.g. under the
/// poster's mutex); the executor never touches a task after its run() has returned, so the
/// poster may destroy or re-post it from then on. Not copyable or movable (the executor holds
/// its address).
class BackgroundTask {
 public:
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;

  /// The work; runs once per post(), on the lane's thread (or inside post(), see Executor).
  virtual void run() noexcept = 0;

 protected:
  BackgroundTask() = default;
  virtual ~BackgroundTask() = default;

 private:
  friend class BackgroundQueue;
  BackgroundTask* next_ = nullptr;  ///< the queue's link, while queued
};

/// FIFO of posted BackgroundTasks, for Executor implementations: linked through the tasks, no
/// allocation, O(1). Not thread-safe (the executor guards it). A task may be in one queue at a
/// time, once.
class BackgroundQueue {
 public:
  /// Appends `task` (which must not be queued already).
  void push(BackgroundTask& task) noexcept {
    task.next_ = nullptr;
    if (tail_ == nullptr) {
      head_ = &task;
    } else {
      tail_->next_ = &task;
    }
    tail_ = &task;
  }
  /// Removes and returns the oldest task; nullptr when empty.
  BackgroundTask* pop() noexcept {
    BackgroundTask* t = head_;
    if (t == nullptr) return nullptr;
    head_ = t->next_;
    if (head_ == nullptr) tail_ = nullptr;
    t->next_ = nullptr;
    return t;
  }
  /// True when no task is queued.
  bool empty() const noexcept { return head_ == nullptr; }

 private:
  BackgroundTask* head_ = nullptr;
  BackgroundTask* tail_ = nullptr;
};

/// Runs the estimator's parallel and background work (see the file comment). The code that
/// creates an estimator passes one and keeps it alive for the estimator's lifetime.
/// Implementations must be safe to call from several threads; every call may block.
class Executor {
 public:
  virtual ~Executor() = default;

  /// Threads that may run parallel_for's tasks at once, the caller's included (>= 1). A hint;
  /// the core's results never depend on it.
  virtual std::size_t concurrency() const noexcept = 0;

  /// Calls task(i) exactly once for every i in [0, n), on the calling thread and the executor's
  /// threads, in any order and possibly concurrently, and returns when every call has returned
  /// (their effects are then visible to the caller). Tasks must not throw and must not call
  /// parallel_for on the same executor. Allocation-free.
  virtual void parallel_for(std::size_t n, FunctionRef<void(std::size_t)> task) = 0;

  /// Queues `task` on the background lane: lane tasks run one at a time, in post order,
  /// concurrently with the caller; an executor without a lane thread runs it inside post()
  /// instead. `task` must stay alive, and must not be posted again, until its run() has
  /// returned. Allocation-free.
  virtual void post(BackgroundTask& task) = 0;
};

/// Runs everything on the caller's thread: parallel_for calls task(0), ..., task(n - 1) in
/// order; post() runs the task at once, before it returns (a "background" rebuild is then done
/// when the tree starts it and swapped in where the tree would swap a threaded one: at the next
/// write, or with swap_only_on_sync at sync_rebuild(), so results equal a ThreadExecutor's under
/// swap_only_on_sync). No state: thread-safe, allocation-free.
class InlineExecutor final : public Executor {
 public:
  constexpr InlineExecutor() noexcept = default;
  /// 1: the caller's thread.
  std::size_t concurrency() const noexcept override { return 1; }
  /// task(0), ..., task(n - 1) in order on the caller's thread.
  void parallel_for(std::size_t n, FunctionRef<void(std::size_t)> task) override {
    for (std::size_t i = 0; i < n; ++i) task(i);
  }
  /// Runs `task` now.
  void post(BackgroundTask& task) override { task.run(); }
};

/// The process's shared InlineExecutor (stateless, so one serves every caller): the default of
/// the core's constructors that take an executor.
inline Executor& inline_executor() noexcept {
  static constinit InlineExecutor executor;
  return executor;
}

}  // namespace liod
