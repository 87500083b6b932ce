#pragma once
/// @file notifier.hpp
/// Blocking wait without sleeps or locks on the hot path: the estimator thread waits for "any
/// input ring has data, or stop was requested" with a time-out; producers call notify() after
/// each push.
///
/// Why an eventfd and not std::atomic::wait: C++20 atomic wait has no time-out, and the waiter
/// must wake periodically (watchdog, gap detection) even when every device is silent. A raw
/// futex with FUTEX_WAIT's relative time-out would also work; an eventfd (eventfd(2)) was chosen
/// because it is pollable: a device thread can wait on its UDP socket and the stop signal in one
/// poll(), with the same object.
///
/// Protocol (no lost wake-ups, at most one write(2) per wake-up):
///  - notify(): `if (!signaled_.exchange(true)) write(eventfd, 1)`.
///  - wait_for(ready, timeout): loop { signaled_.exchange(false); if stop -> kStopped;
///    if ready() -> kReady; ppoll(eventfd, remaining); drain the eventfd }.
///  Every modification of signaled_ is a read-modify-write (acq_rel), so when the waiter's
///  exchange reads `true` it synchronises with the notifying thread's exchange, and the data that
///  thread pushed before notify() is visible to ready(). When the waiter's exchange comes first,
///  the next notify() reads `false` and writes the eventfd, which stays readable until drained,
///  so a ppoll() entered later returns at once. Spurious returns of ppoll() only cost a loop.
///
/// Thread-safety: notify() and request_stop() from any thread; wait_for() from one thread at a
/// time (a single waiter). No allocation after create().

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <expected>
#include <memory>
#include <string>

namespace liod::runtime {

enum class WaitResult {
  kReady,    ///< the predicate returned true
  kStopped,  ///< request_stop() was called
  kTimeout,  ///< the time-out elapsed with the predicate false
};

class Notifier {
 public:
  /// Longest wait_for() time-out (keeps the deadline arithmetic far from overflow).
  static constexpr std::chrono::nanoseconds kMaxTimeout = std::chrono::hours(24 * 365);

  /// Opens the eventfd; the error names the failing call and errno's text.
  static std::expected<std::unique_ptr<Notifier>, std::string> create();

  ~Notifier();
  Notifier(const Notifier&) = delete;
  Notifier& operator=(const Notifier&) = delete;

  /// Any thread. Wakes the waiter (cheap when it is already signalled: one atomic exchange).
  void notify() noexcept;

  /// Any thread. Makes every current and future wait_for() return kStopped.
  void request_stop() noexcept;
  bool stop_requested() const noexcept { return stop_.load(std::memory_order_acquire); }

  /// Waiter thread. Returns kStopped once stop is requested, kReady as soon as ready() is true,
  /// kTimeout when `timeout` (steady clock) elapsed first. ready() is called on this thread,
  /// at least once, and must not block. Time-outs beyond kMaxTimeout are shortened to it.
  template <typename Ready>
  WaitResult wait_for(Ready&& ready, std::chrono::nanoseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + std::min(timeout, kMaxTimeout);
    for (;;) {
      signaled_.exchange(false, std::memory_order_acq_rel);
      if (stop_requested()) return WaitResult::kStopped;
      if (ready()) return WaitResult::kReady;
      const auto remaining = deadline - std::chrono::steady_clock::now();
      if (remaining <= std::chrono::nanoseconds::zero()) return WaitResult::kTimeout;
      block(std::chrono::duration_cast<std::chrono::nanoseconds>(remaining));
    }
  }

  /// The eventfd, readable while a notification is pending (to combine with other fds in a
  /// poll(); a thread doing so must call consume() after it became readable).
  int fd() const noexcept { return fd_; }

  /// Drains a pending notification of the eventfd (non-blocking).
  void consume() noexcept;

  /// Number of write(2) calls notify() made (wake-ups delivered through the kernel).
  std::uint64_t kernel_wakeups() const noexcept {
    return kernel_wakeups_.load(std::memory_order_relaxed);
  }

 private:
  explicit Notifier(int fd) : fd_(fd) {}
  /// ppoll() on the eventfd for at most `timeout`, then drain it.
  void block(std::chrono::nanoseconds timeout) noexcept;

  int fd_ = -1;
  std::atomic<bool> signaled_{false};
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> kernel_wakeups_{0};
};

}  // namespace liod::runtime
