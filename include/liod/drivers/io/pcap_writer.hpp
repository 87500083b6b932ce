#pragma once
/// @file pcap_writer.hpp
/// Writes UDP datagrams as a nanosecond-resolution pcap file (link type Ethernet), the format
/// `tcpdump --time-stamp-precision=nano` records, so that recordings made by liod (the simulator,
/// tests) read back like a real sensor's capture. Each datagram becomes Ethernet II + IPv4 (RFC
/// 791)
/// + UDP (RFC 768) with correct lengths, the IPv4 header checksum (RFC 791 section 3.1, the
/// one's-complement sum of RFC 1071) and the UDP checksum over the pseudo header. A datagram whose
/// IPv4 packet exceeds the MTU is split into IPv4 fragments the way a host stack sends it (fragment
/// data a multiple of 8 bytes, More Fragments on all but the last, one identification per
/// datagram).
///
/// Thread-safety: a PcapWriter is a single-threaded object; distinct writers are independent.

#include <array>
#include <cstdint>
#include <expected>
#include <memory>
#include <string>

#include "liod/drivers/io/pcap_reader.hpp"

namespace liod::drivers::io {

/// How frames are built.
struct PcapWriterOptions {
  /// Largest IPv4 packet per frame [bytes] (header included), as the link's MTU; 68 .. 65535.
  std::size_t mtu_bytes = 1500;
  /// Ethernet source address (locally administered by default).
  std::array<std::uint8_t, 6> source_mac{0x02, 0x00, 0x00, 0x00, 0x00, 0x01};
  /// Ethernet destination for unicast datagrams; multicast destinations (224.0.0.0/4) get the
  /// RFC 1112 section 6.4 mapping 01:00:5e + the low 23 bits of the group instead.
  std::array<std::uint8_t, 6> destination_mac{0x02, 0x00, 0x00, 0x00, 0x00, 0x02};
  std::uint8_t ttl = 64;  ///< IPv4 time to live
};

/// What has been written so far.
struct PcapWriterCounters {
  std::uint64_t datagrams_written = 0;     ///< UDP datagrams accepted by write()
  std::uint64_t frames_written = 0;        ///< link-layer records in the file
  std::uint64_t datagrams_fragmented = 0;  ///< datagrams that needed more than one frame
};

/// Sequential writer of a pcap file. A moved-from writer may only be destroyed or assigned to.
/// The file is complete once close() returned (or the writer was destroyed).
class PcapWriter {
 public:
  /// Creates (truncates) `path`; the error names the file and the reason (also a bad MTU).
  static std::expected<PcapWriter, std::string> create(const std::string& path,
                                                       PcapWriterOptions options = {});

  PcapWriter(PcapWriter&&) noexcept;
  PcapWriter& operator=(PcapWriter&&) noexcept;
  PcapWriter(const PcapWriter&) = delete;
  PcapWriter& operator=(const PcapWriter&) = delete;
  ~PcapWriter();

  /// Writes one datagram stamped `datagram.capture_ns` [ns since the Unix epoch, >= 0]. IPv4
  /// addresses only; the error names the reason (IPv6, payload over 65507 bytes, closed writer,
  /// negative stamp, write failure) and nothing is written then.
  std::expected<void, std::string> write(const UdpDatagram& datagram);

  /// Flushes buffered frames to the file; the error names the file.
  std::expected<void, std::string> flush();
  /// Flushes and closes the file; later writes fail. Idempotent.
  std::expected<void, std::string> close();

  [[nodiscard]] const PcapWriterCounters& counters() const;

 private:
  struct Impl;
  explicit PcapWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod::drivers::io
