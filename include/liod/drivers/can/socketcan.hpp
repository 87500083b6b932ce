#pragma once
/// @file socketcan.hpp
/// A raw SocketCAN socket (PF_CAN, SOCK_RAW, CAN_RAW) bound to one interface: kernel identifier
/// filters (CAN_RAW_FILTER), kernel receive stamps (SO_TIMESTAMPNS, CLOCK_REALTIME), kernel drop
/// counts (SO_RXQ_OVFL), error frames (CAN_RAW_ERR_FILTER) tracked as a bus state. Non-blocking;
/// receive() waits at most its timeout in poll(2).
///
/// Thread-safety: a CanSocket is a single-threaded object; distinct sockets are independent.

#include <chrono>
#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <vector>

#include "liod/drivers/can/can_frame.hpp"

namespace liod::drivers::can {

/// Accepts frames whose identifier satisfies (id & mask) == (filter.id & mask) and whose format
/// (standard/extended) matches. Remote frames are never accepted.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
};

/// Exactly one identifier.
CanFilter exact_filter(std::uint32_t id, bool extended);

/// Every J1939 frame of a PDU2 (PF >= 240) parameter group `pgn`, any priority, from
/// `source_address` or any sender.
CanFilter j1939_pgn_filter(std::uint32_t pgn, std::optional<std::uint8_t> source_address);

struct CanSocketOptions {
  std::string interface;           ///< e.g. "can0", "vcan0"
  std::vector<CanFilter> filters;  ///< empty: receive every data frame
  bool error_frames = true;        ///< receive error frames (all classes) and track the bus state
  /// Receive queue size [bytes] (SO_RCVBUFFORCE when privileged, else SO_RCVBUF capped by
  /// net.core.rmem_max); 0 keeps the system default.
  int receive_buffer_bytes = 0;
};

/// Counters since open().
struct CanSocketCounters {
  std::uint64_t frames = 0;  ///< data and remote frames received
  std::uint64_t error_frames = 0;
  std::uint64_t missing_stamps = 0;  ///< frames without a kernel time stamp
  std::uint64_t kernel_drops = 0;    ///< frames the kernel dropped (receive queue full)
  std::uint64_t frames_sent = 0;
  std::uint64_t error_warning_events = 0;
  std::uint64_t error_passive_events = 0;
  std::uint64_t bus_off_events = 0;
  std::uint64_t restarts = 0;
};

class CanSocket {
 public:
  /// Opens and binds the socket. Errors name the cause: no AF_CAN in the kernel (modules can and
  /// can-raw missing), unknown interface, a refused option.
  [[nodiscard]] static std::expected<CanSocket, std::string> open(const CanSocketOptions& options);

  CanSocket(CanSocket&& other) noexcept;
  CanSocket& operator=(CanSocket&& other) noexcept;
  CanSocket(const CanSocket&) = delete;
  CanSocket& operator=(const CanSocket&) = delete;
  ~CanSocket();

  /// Receives one frame into `out` (error frames too, with out.error set; they also update the
  /// bus state). true: a frame; false: nothing arrived within `timeout`; an error names the
  /// interface and the system error.
  std::expected<bool, std::string> receive(CanFrame& out, std::chrono::milliseconds timeout);

  /// Sends one frame (error frames are sent with CAN_ERR_FLAG, which only virtual buses accept).
  /// false when the send queue is full (try again); an error for anything else.
  std::expected<bool, std::string> send(const CanFrame& frame);

  [[nodiscard]] CanBusState bus_state() const { return bus_state_; }
  [[nodiscard]] const CanErrorInfo& last_error() const { return last_error_; }
  [[nodiscard]] const CanSocketCounters& counters() const { return counters_; }
  [[nodiscard]] const std::string& interface() const { return interface_; }
  [[nodiscard]] int fd() const { return fd_; }

 private:
  CanSocket(int fd, std::string interface) : fd_(fd), interface_(std::move(interface)) {}
  std::expected<bool, std::string> read_one(CanFrame& out);

  int fd_ = -1;
  std::string interface_;
  CanBusState bus_state_ = CanBusState::kErrorActive;
  CanErrorInfo last_error_;
  CanSocketCounters counters_;
  std::uint32_t last_drop_count_ = 0;
};

}  // namespace liod::drivers::can
