#include "liod/runtime/notifier.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <ctime>

namespace liod::runtime {

std::expected<std::unique_ptr<Notifier>, std::string> Notifier::create() {
  const int fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (fd < 0) {
    return std::unexpected(
        std::string("Notifier: eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC) failed: ") +
        std::strerror(errno));
  }
  return std::unique_ptr<Notifier>(new Notifier(fd));
}

Notifier::~Notifier() {
  if (fd_ >= 0) ::close(fd_);
}

void Notifier::notify() noexcept {
  if (signaled_.exchange(true, std::memory_order_acq_rel)) return;  // a wake-up is pending
  const std::uint64_t one = 1;
  // EAGAIN would mean the counter is at its maximum: a wake-up is pending anyway.
  while (::write(fd_, &one, sizeof(one)) < 0 && errno == EINTR) {
  }
  kernel_wakeups_.fetch_add(1, std::memory_order_relaxed);
}

void Notifier::request_stop() noexcept {
  stop_.store(true, std::memory_order_release);
  notify();  // the waiter's next exchange of signaled_ synchronises with this one
}

void Notifier::consume() noexcept {
  std::uint64_t value = 0;
  while (::read(fd_, &value, sizeof(value)) < 0 && errno == EINTR) {
  }
}

void Notifier::block(std::chrono::nanoseconds timeout) noexcept {
  const auto ns = timeout.count();
  timespec ts{};
  ts.tv_sec = static_cast<std::time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  pollfd pfd{};
  pfd.fd = fd_;
  pfd.events = POLLIN;
  const int r = ::ppoll(&pfd, 1, &ts, nullptr);
  if (r > 0) consume();  // EINTR or time-out: the caller's loop re-checks
}

}  // namespace liod::runtime
