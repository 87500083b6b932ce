#include "liod/drivers/io/udp_replayer.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

namespace liod::drivers::io {
namespace {

/// Closes a socket descriptor on scope exit.
class SocketGuard {
 public:
  explicit SocketGuard(int fd) : fd_(fd) {}
  SocketGuard(const SocketGuard&) = delete;
  SocketGuard& operator=(const SocketGuard&) = delete;
  ~SocketGuard() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int fd() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

std::expected<ReplayStats, std::string> replay_udp(PcapReader& reader, const ReplayOptions& options,
                                                   const std::atomic<bool>* stop) {
  sockaddr_in target{};
  target.sin_family = AF_INET;
  if (::inet_pton(AF_INET, options.address.c_str(), &target.sin_addr) != 1) {
    return std::unexpected("replay: not an IPv4 address: '" + options.address + "'");
  }
  const SocketGuard socket_fd(::socket(AF_INET, SOCK_DGRAM, 0));
  if (socket_fd.fd() < 0) {
    return std::unexpected(std::string("replay: socket(): ") + std::strerror(errno));
  }
  using Clock = std::chrono::steady_clock;
  ReplayStats stats;
  UdpDatagram datagram;
  std::optional<StampNs> first_ns = options.origin_ns;  // the pace's time base
  std::optional<StampNs> sent_first_ns;
  const Clock::time_point wall_start = options.start.value_or(Clock::now());
  while (true) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      stats.stopped = true;
      break;
    }
    const ReadStatus status = reader.next(datagram);
    if (status == ReadStatus::kError) return std::unexpected(reader.error());
    if (status == ReadStatus::kEnd) break;
    if (!first_ns) first_ns = datagram.capture_ns;
    if (!sent_first_ns) sent_first_ns = datagram.capture_ns;
    const StampNs since_first_ns = datagram.capture_ns - *first_ns;
    if (options.speed > 0.0 && since_first_ns > 0) {
      const auto due = wall_start + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                        static_cast<double>(since_first_ns) / options.speed));
      std::this_thread::sleep_until(due);
    }
    target.sin_port = htons(options.port.value_or(datagram.destination_port));
    const ssize_t sent = ::sendto(socket_fd.fd(), datagram.payload.data(), datagram.payload.size(),
                                  0, reinterpret_cast<const sockaddr*>(&target), sizeof(target));
    if (sent < 0) {
      ++stats.send_errors;
    } else {
      ++stats.datagrams_sent;
      stats.recorded_span_ns = datagram.capture_ns - *sent_first_ns;
    }
  }
  stats.wall_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - wall_start).count();
  return stats;
}

}  // namespace liod::drivers::io
