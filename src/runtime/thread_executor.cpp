#include "liod/runtime/thread_executor.hpp"

namespace liod::runtime {

ThreadExecutor::ThreadExecutor(const ThreadExecutorConfig& config) {
  pool_.reserve(config.pool_threads);
  for (std::size_t i = 0; i < config.pool_threads; ++i) {
    pool_.emplace_back([this, role = config.role, name = config.pool_name] {
      set_thread_role(role, name);
      pool_loop();
    });
  }
  if (config.background_lane) {
    lane_ = std::thread([this, role = config.role, name = config.lane_name] {
      set_thread_role(role, name);
      lane_loop();
    });
  }
}

ThreadExecutor::~ThreadExecutor() {
  {
    const std::lock_guard lock(lane_mutex_);
    stop_lane_ = true;
  }
  lane_cv_.notify_all();
  if (lane_.joinable()) lane_.join();
  {
    const std::lock_guard lock(mutex_);
    stop_pool_ = true;
  }
  start_cv_.notify_all();
  for (std::thread& t : pool_) t.join();
}

std::size_t ThreadExecutor::concurrency() const noexcept {
  return pool_.size() + 1;
}

void ThreadExecutor::parallel_for(std::size_t n, FunctionRef<void(std::size_t)> task) {
  if (n <= 1 || pool_.empty()) {
    for (std::size_t i = 0; i < n; ++i) task(i);
    return;
  }
  const std::lock_guard call(call_mutex_);
  std::unique_lock lock(mutex_);
  task_.emplace(task);
  n_ = n;
  next_ = 0;
  done_ = 0;
  ++generation_;
  start_cv_.notify_all();
  work_off(lock);
  done_cv_.wait(lock, [this] { return done_ == n_; });
  task_.reset();
}

void ThreadExecutor::work_off(std::unique_lock<std::mutex>& lock) {
  while (next_ < n_) {
    const std::size_t i = next_++;
    const FunctionRef<void(std::size_t)> task = *task_;
    lock.unlock();
    task(i);
    lock.lock();
    if (++done_ == n_) done_cv_.notify_all();
  }
}

void ThreadExecutor::pool_loop() {
  std::uint64_t seen = 0;
  std::unique_lock lock(mutex_);
  for (;;) {
    start_cv_.wait(lock, [&] { return stop_pool_ || generation_ != seen; });
    if (stop_pool_) return;
    seen = generation_;
    work_off(lock);
  }
}

void ThreadExecutor::post(BackgroundTask& task) {
  if (!lane_.joinable()) {
    task.run();
    return;
  }
  {
    const std::lock_guard lock(lane_mutex_);
    queue_.push(task);
  }
  lane_cv_.notify_one();
}

void ThreadExecutor::lane_loop() {
  std::unique_lock lock(lane_mutex_);
  for (;;) {
    lane_cv_.wait(lock, [this] { return stop_lane_ || !queue_.empty(); });
    BackgroundTask* task = queue_.pop();
    if (task == nullptr) return;  // stopping, and every queued task has run
    lock.unlock();
    task->run();  // the task may be destroyed from here on: not touched again
    lock.lock();
  }
}

}  // namespace liod::runtime
