#pragma once
/// @file udp_receiver.hpp
/// Live UDP input from a sensor (Linux): one IPv4 socket bound to an address and port, a large
/// receive buffer, batched receive with recvmmsg(2) into buffers allocated once, kernel receive
/// time stamps (SO_TIMESTAMPNS, CLOCK_REALTIME), the kernel's drop counter (SO_RXQ_OVFL), an
/// optional source-address filter so only the configured sensor is accepted, and an optional
/// multicast join (IP_ADD_MEMBERSHIP on a given interface address).
///
/// Thread-safety: a UdpReceiver is a single-threaded object. receive() waits at most its timeout,
/// so a thread looping on it can be stopped through a flag it checks between calls (see run()).

#include <atomic>
#include <cstdint>
#include <expected>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "liod/drivers/io/udp_datagram.hpp"

namespace liod::drivers::io {

/// How the socket is set up.
struct UdpReceiverOptions {
  std::string bind_address = "0.0.0.0";  ///< IPv4 address to bind (a multicast group may be bound)
  std::uint16_t port = 0;                ///< UDP port; 0 picks a free one (see bound_port())
  /// Accept only datagrams from this address (others are counted in `filtered_source`).
  std::optional<IpAddress> source;
  /// ... and, if set, only from this source port.
  std::optional<std::uint16_t> source_port;
  /// Multicast group to join (e.g. "239.255.0.1"); unset: unicast/broadcast only.
  std::optional<std::string> multicast_group;
  /// Address of the local interface that joins the group; "0.0.0.0" lets the kernel choose.
  std::string multicast_interface = "0.0.0.0";
  /// SO_RCVBUF requested [bytes]; as root SO_RCVBUFFORCE is tried first, so net.core.rmem_max
  /// does not cap it. What the kernel granted is reported by receive_buffer_granted_bytes().
  int receive_buffer_bytes = 16 * 1024 * 1024;
  std::size_t batch_size = 64;  ///< datagrams per recvmmsg call, 1 .. 1024
  /// Buffer per datagram [bytes]; longer datagrams are truncated by the kernel, counted and
  /// dropped. 1 .. 65507.
  std::size_t max_datagram_bytes = 65507;
  /// false (default): the port is bound exclusively, so no other socket (another daemon, any
  /// user's process) can bind it while this one is open, and open() fails when one already has
  /// it. true: SO_REUSEADDR and SO_REUSEPORT, so other sockets may bind the port too, and the
  /// kernel may hand them the datagrams instead (unicast goes to one socket only).
  bool share_port = false;
};

/// Counters since open(). Every datagram the kernel handed over lands in exactly one of accepted,
/// filtered_source or truncated: received == accepted + filtered_source + truncated.
struct UdpReceiverCounters {
  std::uint64_t received = 0;            ///< datagrams read from the socket
  std::uint64_t accepted = 0;            ///< datagrams returned by receive()
  std::uint64_t filtered_source = 0;     ///< from an address/port other than the configured sensor
  std::uint64_t truncated = 0;           ///< longer than max_datagram_bytes (MSG_TRUNC)
  std::uint64_t kernel_drops = 0;        ///< dropped by the kernel for lack of buffer (SO_RXQ_OVFL)
  std::uint64_t missing_timestamps = 0;  ///< no kernel stamp; the user-space clock was used
  std::uint64_t batches = 0;             ///< recvmmsg calls that returned datagrams
  std::uint64_t receive_errors = 0;      ///< recvmmsg/poll failures other than EAGAIN/EINTR
};

/// A bound UDP socket receiving in batches. A moved-from receiver may only be destroyed or
/// assigned to.
class UdpReceiver {
 public:
  /// Opens and binds the socket; the error names the option, address or system call that failed.
  /// A port another socket holds (EADDRINUSE) says so and how to find the process holding it.
  static std::expected<UdpReceiver, std::string> open(const UdpReceiverOptions& options);

  UdpReceiver(UdpReceiver&&) noexcept;
  UdpReceiver& operator=(UdpReceiver&&) noexcept;
  UdpReceiver(const UdpReceiver&) = delete;
  UdpReceiver& operator=(const UdpReceiver&) = delete;
  ~UdpReceiver();

  /// Waits up to `timeout_ms` (0: do not wait) for datagrams and returns one batch of accepted
  /// ones (possibly empty on timeout or when all were filtered). capture_ns is the kernel receive
  /// stamp [ns since the Unix epoch]; destination is the datagram's IP destination (IP_PKTINFO,
  /// e.g. the multicast group) and destination_port the bound port. The views stay valid until the
  /// next receive(). No allocation. An error (naming the call) only for a failure of the socket
  /// itself.
  std::expected<std::span<const UdpDatagram>, std::string> receive(int timeout_ms);

  /// Calls `handler` for every accepted datagram until `stop` becomes true (checked at least every
  /// `timeout_ms`) or a socket error (returned).
  std::expected<void, std::string> run(const std::function<void(const UdpDatagram&)>& handler,
                                       const std::atomic<bool>& stop, int timeout_ms = 100);

  [[nodiscard]] const UdpReceiverCounters& counters() const;
  [[nodiscard]] std::uint16_t bound_port() const;
  [[nodiscard]] int receive_buffer_requested_bytes() const;
  /// SO_RCVBUF as getsockopt reports it (Linux doubles the request for its bookkeeping, socket(7)).
  [[nodiscard]] int receive_buffer_granted_bytes() const;

 private:
  struct Impl;
  explicit UdpReceiver(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod::drivers::io
