#pragma once
/// @file udp_replayer.hpp
/// Sends a recording's UDP datagrams to a live UDP address at their recorded pace (scaled), so that
/// live-input code paths can be tested end to end from a pcap.
///
/// Thread-safety: replay_udp blocks the calling thread; it may be stopped from another thread
/// through the `stop` flag.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <expected>
#include <optional>
#include <string>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::io {

struct ReplayOptions {
  std::string address = "127.0.0.1";  ///< IPv4 destination of every datagram
  std::optional<std::uint16_t> port;  ///< destination port; unset: the recorded one
  double speed = 1.0;                 ///< pace factor (2 = twice as fast); <= 0: no pacing
  /// A common time base for several replays sent side by side (one per port, each on its own
  /// thread): the capture time sent at `start` and that wall time (steady clock). Unset: the
  /// reader's first datagram, sent when replay_udp begins, which shifts streams whose first
  /// datagrams were captured at different times against each other.
  std::optional<StampNs> origin_ns;
  std::optional<std::chrono::steady_clock::time_point> start;
};

struct ReplayStats {
  std::uint64_t datagrams_sent = 0;
  std::uint64_t send_errors = 0;  ///< sendto failures (e.g. ECONNREFUSED), skipped
  StampNs recorded_span_ns = 0;   ///< last minus first capture stamp of what was sent
  StampNs wall_ns = 0;            ///< wall time the replay took [ns]
  bool stopped = false;           ///< ended by the stop flag
};

/// Replays every datagram `reader` yields (its filter applies) until its end, an error of the file
/// (returned as the error, naming it) or `stop` becoming true. Errors of the address name it.
std::expected<ReplayStats, std::string> replay_udp(PcapReader& reader, const ReplayOptions& options,
                                                   const std::atomic<bool>* stop = nullptr);

}  // namespace liod::drivers::io
