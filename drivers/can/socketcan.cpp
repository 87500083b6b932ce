#include "liod/drivers/can/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <utility>

#include "text.hpp"

namespace liod::drivers::can {

namespace {

std::string errno_text(int err) {
  return std::strerror(err);
}

// Room for the receive stamp and the drop counter control messages.
constexpr std::size_t kControlBytes =
    CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(std::uint32_t));

template <typename T>
bool set_option(int fd, int level, int name, const T& value) {
  return ::setsockopt(fd, level, name, &value, sizeof(value)) == 0;
}

}  // namespace

CanFilter exact_filter(std::uint32_t id, bool extended) {
  return {id, extended ? kExtendedIdMask : kStandardIdMask, extended};
}

CanFilter j1939_pgn_filter(std::uint32_t pgn, std::optional<std::uint8_t> source_address) {
  constexpr std::uint32_t kPgnFieldMask = 0x3FFFFu << 8;  // identifier bits 8..25
  constexpr std::uint32_t kSourceMask = 0xFF;
  CanFilter f;
  f.extended = true;
  f.id = (pgn << 8) | source_address.value_or(0);
  f.mask = kPgnFieldMask | (source_address ? kSourceMask : 0u);
  return f;
}

std::expected<CanSocket, std::string> CanSocket::open(const CanSocketOptions& options) {
  if (options.interface.empty() || options.interface.size() >= IFNAMSIZ) {
    return std::unexpected(text::fmt("CAN interface name '{}' must have 1 to {} characters",
                                     options.interface, IFNAMSIZ - 1));
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT) {
      return std::unexpected(text::fmt(
          "SocketCAN is not available: socket(AF_CAN, SOCK_RAW, CAN_RAW) failed: {} (this kernel "
          "has no AF_CAN / CAN_RAW; load the kernel modules can and can-raw)",
          errno_text(err)));
    }
    return std::unexpected(
        text::fmt("socket(AF_CAN, SOCK_RAW, CAN_RAW) failed: {}", errno_text(err)));
  }
  CanSocket sock(fd, options.interface);
  const unsigned index = ::if_nametoindex(options.interface.c_str());
  if (index == 0) {
    return std::unexpected(
        text::fmt("CAN interface '{}' not found: {}", options.interface, errno_text(errno)));
  }
  if (!options.filters.empty()) {
    std::vector<struct can_filter> filters;
    filters.reserve(options.filters.size());
    for (const CanFilter& f : options.filters) {
      const std::uint32_t id_mask = f.extended ? kExtendedIdMask : kStandardIdMask;
      struct can_filter k {};
      k.can_id = (f.id & id_mask) | (f.extended ? CAN_EFF_FLAG : 0u);
      k.can_mask = (f.mask & id_mask) | CAN_EFF_FLAG | CAN_RTR_FLAG;
      filters.push_back(k);
    }
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                     static_cast<socklen_t>(filters.size() * sizeof(struct can_filter))) != 0) {
      return std::unexpected(text::fmt("CAN interface '{}': CAN_RAW_FILTER refused: {}",
                                       options.interface, errno_text(errno)));
    }
  }
  const can_err_mask_t err_mask = options.error_frames ? CAN_ERR_MASK : 0u;
  if (!set_option(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, err_mask)) {
    return std::unexpected(text::fmt("CAN interface '{}': CAN_RAW_ERR_FILTER refused: {}",
                                     options.interface, errno_text(errno)));
  }
  const int on = 1;
  if (!set_option(fd, SOL_SOCKET, SO_TIMESTAMPNS, on)) {
    return std::unexpected(text::fmt("CAN interface '{}': SO_TIMESTAMPNS refused: {}",
                                     options.interface, errno_text(errno)));
  }
  if (!set_option(fd, SOL_SOCKET, SO_RXQ_OVFL, on)) {
    return std::unexpected(text::fmt("CAN interface '{}': SO_RXQ_OVFL refused: {}",
                                     options.interface, errno_text(errno)));
  }
  // SO_RCVBUFFORCE (privileged) may exceed net.core.rmem_max; otherwise SO_RCVBUF, capped by it.
  if (options.receive_buffer_bytes > 0 &&
      !set_option(fd, SOL_SOCKET, SO_RCVBUFFORCE, options.receive_buffer_bytes) &&
      !set_option(fd, SOL_SOCKET, SO_RCVBUF, options.receive_buffer_bytes)) {
    return std::unexpected(text::fmt("CAN interface '{}': SO_RCVBUF {} refused: {}",
                                     options.interface, options.receive_buffer_bytes,
                                     errno_text(errno)));
  }
  struct sockaddr_can addr {};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<const struct sockaddr*>(&addr), sizeof(addr)) != 0) {
    return std::unexpected(
        text::fmt("CAN interface '{}': bind failed: {}", options.interface, errno_text(errno)));
  }
  return sock;
}

CanSocket::CanSocket(CanSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      interface_(std::move(other.interface_)),
      bus_state_(other.bus_state_),
      last_error_(other.last_error_),
      counters_(other.counters_),
      last_drop_count_(other.last_drop_count_) {}

CanSocket& CanSocket::operator=(CanSocket&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    interface_ = std::move(other.interface_);
    bus_state_ = other.bus_state_;
    last_error_ = other.last_error_;
    counters_ = other.counters_;
    last_drop_count_ = other.last_drop_count_;
  }
  return *this;
}

CanSocket::~CanSocket() {
  if (fd_ >= 0) ::close(fd_);
}

std::expected<bool, std::string> CanSocket::read_one(CanFrame& out) {
  struct can_frame raw {};
  struct iovec iov {};
  iov.iov_base = &raw;
  iov.iov_len = sizeof(raw);
  alignas(struct cmsghdr) std::array<char, kControlBytes> control{};
  struct msghdr msg {};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control.data();
  msg.msg_controllen = control.size();
  const ssize_t n = ::recvmsg(fd_, &msg, 0);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return false;
    return std::unexpected(
        text::fmt("CAN interface '{}': recvmsg failed: {}", interface_, errno_text(errno)));
  }
  if (static_cast<std::size_t>(n) != sizeof(raw)) {
    return std::unexpected(
        text::fmt("CAN interface '{}': received {} bytes, expected a {}-byte "
                  "classic CAN frame",
                  interface_, n, sizeof(raw)));
  }
  CanFrame f;
  f.error = (raw.can_id & CAN_ERR_FLAG) != 0;
  f.extended = !f.error && (raw.can_id & CAN_EFF_FLAG) != 0;
  f.remote = !f.error && (raw.can_id & CAN_RTR_FLAG) != 0;
  f.id = f.error ? (raw.can_id & CAN_ERR_MASK)
                 : (raw.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK));
  f.dlc = raw.len > kMaxDataLength ? kMaxDataLength : raw.len;
  std::memcpy(f.data.data(), raw.data, kMaxDataLength);
  for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(struct timespec))) {
      struct timespec ts {};
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      f.stamp_ns = static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
    } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::uint32_t dropped = 0;
      std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
      counters_.kernel_drops += dropped - last_drop_count_;  // wraps like the kernel counter
      last_drop_count_ = dropped;
    }
  }
  if (f.stamp_ns == 0) ++counters_.missing_stamps;
  if (f.error) {
    ++counters_.error_frames;
    last_error_ = interpret_error_frame(f);
    const CanBusState next = next_bus_state(bus_state_, last_error_);
    if (last_error_.restarted) ++counters_.restarts;
    if (next != bus_state_) {
      if (next == CanBusState::kBusOff) ++counters_.bus_off_events;
      if (next == CanBusState::kErrorPassive) ++counters_.error_passive_events;
      if (next == CanBusState::kErrorWarning) ++counters_.error_warning_events;
    }
    bus_state_ = next;
  } else {
    ++counters_.frames;
  }
  out = f;
  return true;
}

std::expected<bool, std::string> CanSocket::receive(CanFrame& out,
                                                    std::chrono::milliseconds timeout) {
  auto got = read_one(out);
  if (!got || *got) return got;
  struct pollfd p {};
  p.fd = fd_;
  p.events = POLLIN;
  const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  if (r == 0 || (r < 0 && errno == EINTR)) return false;
  if (r < 0) {
    return std::unexpected(
        text::fmt("CAN interface '{}': poll failed: {}", interface_, errno_text(errno)));
  }
  if ((p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (p.revents & POLLIN) == 0) {
    return std::unexpected(
        text::fmt("CAN interface '{}' reported an error or went down "
                  "(poll revents 0x{:x})",
                  interface_, static_cast<unsigned>(p.revents)));
  }
  return read_one(out);
}

std::expected<bool, std::string> CanSocket::send(const CanFrame& frame) {
  struct can_frame raw {};
  if (frame.error) {
    raw.can_id = (frame.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  } else if (frame.extended) {
    raw.can_id = (frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    raw.can_id = frame.id & CAN_SFF_MASK;
  }
  if (frame.remote) raw.can_id |= CAN_RTR_FLAG;
  raw.len = frame.dlc > kMaxDataLength ? kMaxDataLength : frame.dlc;
  std::memcpy(raw.data, frame.data.data(), kMaxDataLength);
  const ssize_t n = ::write(fd_, &raw, sizeof(raw));
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS || errno == EINTR) return false;
    return std::unexpected(
        text::fmt("CAN interface '{}': write failed: {}", interface_, errno_text(errno)));
  }
  if (static_cast<std::size_t>(n) != sizeof(raw)) {
    return std::unexpected(text::fmt("CAN interface '{}': short write of {} bytes", interface_, n));
  }
  ++counters_.frames_sent;
  return true;
}

}  // namespace liod::drivers::can
