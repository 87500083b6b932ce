#pragma once
/// @file failure_episodes.hpp
/// The failures of an operation a device thread retries (a socket's receive): counted, grouped
/// into episodes (the failures between two successes), the last error kept, and a bounded
/// exponential back-off between the tries of an episode, so that a persistent error neither
/// spins a core nor floods the log (a reporter logs once per episode, see episodes()).
///
/// Thread-safety: on_failure() and on_success() from one thread (the one retrying); the
/// accessors from any thread. on_success() is lock-free and allocation-free (the hot path);
/// on_failure() takes a lock and copies the error (a rare event).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace liod::runtime {

class FailureEpisodes {
 public:
  /// The first wait of an episode is `first`, each further failure doubles it, up to `max`.
  FailureEpisodes(std::chrono::milliseconds first, std::chrono::milliseconds max)
      : first_(first), max_(std::max(first, max)), next_(first) {}

  /// A failure (`error`: what failed, e.g. "recvmmsg(): Bad file descriptor"): counted, and the
  /// start of an episode after a success. Returns how long to wait before trying again.
  std::chrono::milliseconds on_failure(const std::string& error) {
    {
      const std::lock_guard lock(mutex_);
      last_error_ = error;
    }
    failures_.fetch_add(1, std::memory_order_relaxed);
    if (!failing_.load(std::memory_order_relaxed)) {
      episodes_.fetch_add(1, std::memory_order_relaxed);
      failing_.store(true, std::memory_order_release);
      next_ = first_;
    }
    const std::chrono::milliseconds wait = next_;
    next_ = std::min(next_ * 2, max_);
    return wait;
  }

  /// The operation worked: ends an episode (the next failure starts a new one at `first`).
  void on_success() {
    if (failing_.load(std::memory_order_relaxed)) failing_.store(false, std::memory_order_release);
  }

  /// Failures since construction.
  [[nodiscard]] std::uint64_t failures() const { return failures_.load(std::memory_order_relaxed); }
  /// Episodes begun since construction.
  [[nodiscard]] std::uint64_t episodes() const { return episodes_.load(std::memory_order_relaxed); }
  /// True from a failure until the next success.
  [[nodiscard]] bool failing() const { return failing_.load(std::memory_order_acquire); }
  /// The last failure's error ("" before the first).
  [[nodiscard]] std::string last_error() const {
    const std::lock_guard lock(mutex_);
    return last_error_;
  }

 private:
  const std::chrono::milliseconds first_;
  const std::chrono::milliseconds max_;
  std::chrono::milliseconds next_;  // the retrying thread's
  std::atomic<std::uint64_t> failures_{0};
  std::atomic<std::uint64_t> episodes_{0};
  std::atomic<bool> failing_{false};
  mutable std::mutex mutex_;
  std::string last_error_;  // guarded by mutex_
};

}  // namespace liod::runtime
