#pragma once
/// @file udp_datagram.hpp
/// One UDP datagram as every transport hands it on (the live receiver, the pcap reader, the
/// replayer): addresses, ports, capture time and payload. Vocabulary only, no I/O, so that the
/// live path does not depend on the recording reader.

#include <array>
#include <cstdint>
#include <expected>
#include <string>
#include <string_view>

#include "liod/drivers/bytes.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::io {

/// An IPv4 or IPv6 address, network byte order. IPv4 uses octets[0..3].
struct IpAddress {
  enum class Family : std::uint8_t { kV4, kV6 };
  Family family = Family::kV4;
  std::array<std::uint8_t, 16> octets{};

  /// An IPv4 address from its four octets a.b.c.d.
  static IpAddress v4(std::uint8_t a, std::uint8_t b, std::uint8_t c, std::uint8_t d);
  /// Parses dotted IPv4 ("169.254.1.2") or IPv6 text; an error names the text.
  static std::expected<IpAddress, std::string> parse(std::string_view text);
  /// Dotted IPv4 or RFC 5952 IPv6 text.
  [[nodiscard]] std::string to_string() const;

  friend bool operator==(const IpAddress& a, const IpAddress& b) {
    if (a.family != b.family) return false;
    const std::size_t n = a.family == Family::kV4 ? 4 : 16;
    for (std::size_t i = 0; i < n; ++i) {
      if (a.octets[i] != b.octets[i]) return false;
    }
    return true;
  }
};

/// One UDP datagram of a recording.
struct UdpDatagram {
  /// Capture time of the (last fragment of the) datagram: the kernel receive stamp live, the
  /// capture time in a recording (both CLOCK_REALTIME of the receiving host).
  HostRealNs capture_ns = 0;
  IpAddress source;
  std::uint16_t source_port = 0;
  IpAddress destination;
  std::uint16_t destination_port = 0;
  /// The UDP payload; valid until the reader's next call to next() (or its destruction).
  Bytes payload;
};

}  // namespace liod::drivers::io
