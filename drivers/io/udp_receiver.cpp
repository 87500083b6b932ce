#include "liod/drivers/io/udp_receiver.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <utility>
#include <vector>

namespace liod::drivers::io {
namespace {

constexpr std::size_t kMaxBatch = 1024;
constexpr std::size_t kMaxDatagramBytes = 65507;
/// Room for the SO_TIMESTAMPNS, SO_RXQ_OVFL and IP_PKTINFO control messages, with slack.
constexpr std::size_t kControlBytes = CMSG_SPACE(sizeof(timespec)) +
                                      CMSG_SPACE(sizeof(std::uint32_t)) +
                                      CMSG_SPACE(sizeof(in_pktinfo)) + 64;

std::string errno_text(const char* call) {
  return std::string(call) + ": " + std::strerror(errno);
}

StampNs realtime_now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

std::expected<in_addr, std::string> parse_v4(const std::string& text, const char* what) {
  in_addr a{};
  if (::inet_pton(AF_INET, text.c_str(), &a) != 1) {
    return std::unexpected(std::string("udp receiver: ") + what + " is not an IPv4 address: '" +
                           text + "'");
  }
  return a;
}

IpAddress to_ip(const sockaddr_in& sa) {
  IpAddress ip;
  std::memcpy(ip.octets.data(), &sa.sin_addr.s_addr, 4);
  return ip;
}

}  // namespace

struct UdpReceiver::Impl {
  int fd = -1;
  UdpReceiverOptions options;
  UdpReceiverCounters counters;
  std::uint16_t port = 0;
  int granted_bytes = 0;
  std::uint32_t last_overflow = 0;  ///< last SO_RXQ_OVFL value (cumulative since socket creation)
  std::vector<std::uint8_t> data;   ///< batch_size x max_datagram_bytes
  std::vector<std::uint8_t> control;
  std::vector<sockaddr_in> sources;
  std::vector<iovec> iovecs;
  std::vector<mmsghdr> messages;
  std::vector<UdpDatagram> out;
  IpAddress local_address;

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  void prepare(std::size_t i) {
    iovecs[i].iov_base = data.data() + i * options.max_datagram_bytes;
    iovecs[i].iov_len = options.max_datagram_bytes;
    msghdr& h = messages[i].msg_hdr;
    h.msg_name = &sources[i];
    h.msg_namelen = sizeof(sockaddr_in);
    h.msg_iov = &iovecs[i];
    h.msg_iovlen = 1;
    h.msg_control = control.data() + i * kControlBytes;
    h.msg_controllen = kControlBytes;
    h.msg_flags = 0;
    messages[i].msg_len = 0;
  }

  bool accepts(const sockaddr_in& from) const {
    if (options.source && to_ip(from) != *options.source) return false;
    if (options.source_port && ntohs(from.sin_port) != *options.source_port) return false;
    return true;
  }
};

UdpReceiver::UdpReceiver(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
UdpReceiver::UdpReceiver(UdpReceiver&&) noexcept = default;
UdpReceiver& UdpReceiver::operator=(UdpReceiver&&) noexcept = default;
UdpReceiver::~UdpReceiver() = default;

std::expected<UdpReceiver, std::string> UdpReceiver::open(const UdpReceiverOptions& options) {
  if (options.batch_size == 0 || options.batch_size > kMaxBatch) {
    return std::unexpected("udp receiver: batch_size " + std::to_string(options.batch_size) +
                           " outside [1, 1024]");
  }
  if (options.max_datagram_bytes == 0 || options.max_datagram_bytes > kMaxDatagramBytes) {
    return std::unexpected("udp receiver: max_datagram_bytes " +
                           std::to_string(options.max_datagram_bytes) + " outside [1, 65507]");
  }
  if (options.receive_buffer_bytes < 0) {
    return std::unexpected("udp receiver: receive_buffer_bytes " +
                           std::to_string(options.receive_buffer_bytes) + " is negative");
  }
  if (options.source && options.source->family != IpAddress::Family::kV4) {
    return std::unexpected("udp receiver: source " + options.source->to_string() + " is not IPv4");
  }
  auto bind_addr = parse_v4(options.bind_address, "bind_address");
  if (!bind_addr) return std::unexpected(bind_addr.error());

  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (impl->fd < 0) return std::unexpected("udp receiver: " + errno_text("socket()"));
  const int fd = impl->fd;
  const int one = 1;
  const std::string where = " (" + options.bind_address + ":" + std::to_string(options.port) + ")";
  if (options.share_port) {
    for (const auto& [option, name] : {std::pair{SO_REUSEADDR, "setsockopt(SO_REUSEADDR)"},
                                       std::pair{SO_REUSEPORT, "setsockopt(SO_REUSEPORT)"}}) {
      if (::setsockopt(fd, SOL_SOCKET, option, &one, sizeof(one)) != 0) {
        return std::unexpected("udp receiver: " + errno_text(name) + where);
      }
    }
  }
  if (options.receive_buffer_bytes > 0) {
    const int requested = options.receive_buffer_bytes;
    // SO_RCVBUFFORCE (CAP_NET_ADMIN) may exceed net.core.rmem_max; otherwise the capped request.
    if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &requested, sizeof(requested)) != 0 &&
        ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &requested, sizeof(requested)) != 0) {
      return std::unexpected("udp receiver: " + errno_text("setsockopt(SO_RCVBUF)") + where);
    }
  }
  int granted = 0;
  socklen_t granted_len = sizeof(granted);
  if (::getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &granted, &granted_len) != 0) {
    return std::unexpected("udp receiver: " + errno_text("getsockopt(SO_RCVBUF)") + where);
  }
  impl->granted_bytes = granted;
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one)) != 0) {
    return std::unexpected("udp receiver: " + errno_text("setsockopt(SO_TIMESTAMPNS)") + where);
  }
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) != 0) {
    return std::unexpected("udp receiver: " + errno_text("setsockopt(SO_RXQ_OVFL)") + where);
  }
  if (::setsockopt(fd, IPPROTO_IP, IP_PKTINFO, &one, sizeof(one)) != 0) {
    return std::unexpected("udp receiver: " + errno_text("setsockopt(IP_PKTINFO)") + where);
  }
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(options.port);
  local.sin_addr = *bind_addr;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
    const bool taken = errno == EADDRINUSE;
    std::string message = "udp receiver: " + errno_text("bind()") + where;
    if (taken) {
      const std::string port = std::to_string(options.port);
      message += ": another process holds UDP port " + port +
                 " (find it with `ss -ulpn sport = :" + port + "`)";
    }
    return std::unexpected(message);
  }
  sockaddr_in bound{};
  socklen_t bound_len = sizeof(bound);
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &bound_len) != 0) {
    return std::unexpected("udp receiver: " + errno_text("getsockname()") + where);
  }
  impl->port = ntohs(bound.sin_port);
  impl->local_address = to_ip(bound);

  if (options.multicast_group) {
    auto group = parse_v4(*options.multicast_group, "multicast_group");
    if (!group) return std::unexpected(group.error());
    auto iface = parse_v4(options.multicast_interface, "multicast_interface");
    if (!iface) return std::unexpected(iface.error());
    ip_mreq request{};
    request.imr_multiaddr = *group;
    request.imr_interface = *iface;
    if (::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &request, sizeof(request)) != 0) {
      return std::unexpected("udp receiver: " + errno_text("setsockopt(IP_ADD_MEMBERSHIP)") +
                             " group " + *options.multicast_group + " on interface " +
                             options.multicast_interface);
    }
  }

  const std::size_t n = options.batch_size;
  impl->data.assign(n * options.max_datagram_bytes, 0);
  impl->control.assign(n * kControlBytes, 0);
  impl->sources.assign(n, sockaddr_in{});
  impl->iovecs.assign(n, iovec{});
  impl->messages.assign(n, mmsghdr{});
  impl->out.reserve(n);
  return UdpReceiver(std::move(impl));
}

std::expected<std::span<const UdpDatagram>, std::string> UdpReceiver::receive(int timeout_ms) {
  Impl& s = *impl_;
  s.out.clear();
  const std::size_t n = s.options.batch_size;
  for (std::size_t i = 0; i < n; ++i) s.prepare(i);
  int got = ::recvmmsg(s.fd, s.messages.data(), static_cast<unsigned>(n), MSG_DONTWAIT, nullptr);
  if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) && timeout_ms > 0) {
    pollfd p{s.fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, timeout_ms);
    if (ready < 0) {
      if (errno == EINTR) return std::span<const UdpDatagram>(s.out);
      ++s.counters.receive_errors;
      return std::unexpected("udp receiver: " + errno_text("poll()"));
    }
    if (ready == 0) return std::span<const UdpDatagram>(s.out);
    for (std::size_t i = 0; i < n; ++i) s.prepare(i);
    got = ::recvmmsg(s.fd, s.messages.data(), static_cast<unsigned>(n), MSG_DONTWAIT, nullptr);
  }
  if (got < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
      return std::span<const UdpDatagram>(s.out);
    }
    ++s.counters.receive_errors;
    return std::unexpected("udp receiver: " + errno_text("recvmmsg()"));
  }
  if (got > 0) ++s.counters.batches;
  for (std::size_t i = 0; i < static_cast<std::size_t>(got); ++i) {
    ++s.counters.received;
    msghdr& h = s.messages[i].msg_hdr;
    std::optional<StampNs> stamp;
    IpAddress destination = s.local_address;
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
      if (c->cmsg_level == IPPROTO_IP && c->cmsg_type == IP_PKTINFO &&
          c->cmsg_len >= CMSG_LEN(sizeof(in_pktinfo))) {
        in_pktinfo info{};
        std::memcpy(&info, CMSG_DATA(c), sizeof(info));
        std::memcpy(destination.octets.data(), &info.ipi_addr.s_addr, 4);
        continue;
      }
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SO_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        stamp = static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
      } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
        std::uint32_t overflow = 0;
        std::memcpy(&overflow, CMSG_DATA(c), sizeof(overflow));
        // Cumulative per socket; unsigned difference handles the counter's wrap-around.
        s.counters.kernel_drops += overflow - s.last_overflow;
        s.last_overflow = overflow;
      }
    }
    if ((h.msg_flags & MSG_TRUNC) != 0) {
      ++s.counters.truncated;
      continue;
    }
    if (!s.accepts(s.sources[i])) {
      ++s.counters.filtered_source;
      continue;
    }
    if (!stamp) {
      ++s.counters.missing_timestamps;
      stamp = realtime_now_ns();
    }
    UdpDatagram d;
    d.capture_ns = *stamp;
    d.source = to_ip(s.sources[i]);
    d.source_port = ntohs(s.sources[i].sin_port);
    d.destination = destination;
    d.destination_port = s.port;
    d.payload =
        Bytes(static_cast<const std::uint8_t*>(s.iovecs[i].iov_base), s.messages[i].msg_len);
    s.out.push_back(d);
    ++s.counters.accepted;
  }
  return std::span<const UdpDatagram>(s.out);
}

std::expected<void, std::string> UdpReceiver::run(
    const std::function<void(const UdpDatagram&)>& handler, const std::atomic<bool>& stop,
    int timeout_ms) {
  while (!stop.load(std::memory_order_relaxed)) {
    auto batch = receive(timeout_ms);
    if (!batch) return std::unexpected(batch.error());
    for (const UdpDatagram& d : *batch) handler(d);
  }
  return {};
}

const UdpReceiverCounters& UdpReceiver::counters() const {
  return impl_->counters;
}
std::uint16_t UdpReceiver::bound_port() const {
  return impl_->port;
}
int UdpReceiver::receive_buffer_requested_bytes() const {
  return impl_->options.receive_buffer_bytes;
}
int UdpReceiver::receive_buffer_granted_bytes() const {
  return impl_->granted_bytes;
}

}  // namespace liod::drivers::io
