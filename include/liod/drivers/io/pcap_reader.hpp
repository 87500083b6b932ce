#pragma once
/// @file pcap_reader.hpp
/// Reads recorded LiDAR traffic: UDP datagrams out of pcap (us or ns resolution) and pcapng files,
/// through libpcap. Link types: Ethernet (with 802.1Q / 802.1ad VLAN tags), Linux cooked v1 and v2,
/// raw IPv4/IPv6. IPv4 fragments are reassembled (RFC 791 section 3.2, keyed by source,
/// destination, identification and protocol) in a bounded set of buffers with a timeout counted in
/// packets; IPv6 UDP without fragmentation is read as well.
///
/// Thread-safety: a PcapReader is a single-threaded object; distinct readers are independent.

#include <array>
#include <cstdint>
#include <expected>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/io/udp_datagram.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::io {

/// Which datagrams next() returns; an empty field accepts all.
struct PcapFilter {
  std::vector<std::uint16_t> destination_ports;  ///< accept only these destination ports
  std::optional<IpAddress> source;               ///< accept only datagrams from this address
};

/// Reassembly bounds.
struct PcapReaderOptions {
  std::size_t max_reassemblies = 8;  ///< datagrams reassembled at once; the oldest is evicted
  std::uint64_t reassembly_timeout_packets = 256;  ///< an unfinished datagram expires after this
                                                   ///< many further packets of the file
};

/// What has been seen so far. Every packet read lands in exactly one of: a returned datagram,
/// non_udp, filtered_out, malformed, or an accepted fragment; the fragment completing a datagram
/// also lands in one of the first four, so packets_read == datagrams_returned + non_udp +
/// filtered_out + malformed + fragments_received - datagrams_reassembled.
struct PcapCounters {
  std::uint64_t packets_read = 0;             ///< link-layer records read from the file
  std::uint64_t datagrams_returned = 0;       ///< UDP datagrams handed out by next()
  std::uint64_t non_udp = 0;                  ///< other link types / ethertypes / IP protocols
  std::uint64_t filtered_out = 0;             ///< UDP datagrams rejected by the filter
  std::uint64_t malformed = 0;                ///< truncated headers, bad lengths, bad fragments
  std::uint64_t fragments_received = 0;       ///< IPv4 fragments (UDP) accepted into reassembly
  std::uint64_t datagrams_reassembled = 0;    ///< datagrams completed from fragments
  std::uint64_t incomplete_reassemblies = 0;  ///< fragment sets dropped unfinished (timeout,
                                              ///< eviction, overlap, end of file)
  /// Unfragmented IPv4 UDP datagrams accepted although their IPv4 total length is wrong, because
  /// the UDP length fits the captured bytes exactly (early VLP-16 firmware writes its data
  /// packets' 1234 into its 554-byte position packets). Also counted where they land.
  std::uint64_t ipv4_length_quirks = 0;
};

/// The result of one next() call.
enum class ReadStatus : std::uint8_t {
  kDatagram,  ///< `out` holds a datagram
  kEnd,       ///< end of the file reached; counters are final
  kError,     ///< the file is damaged (e.g. truncated record); see error()
};

/// Sequential reader of UDP datagrams in a pcap or pcapng file. A moved-from reader may only be
/// destroyed or assigned to.
class PcapReader {
 public:
  /// Opens `path`; the error names the file and libpcap's reason.
  static std::expected<PcapReader, std::string> open(const std::string& path,
                                                     PcapFilter filter = {},
                                                     PcapReaderOptions options = {});

  PcapReader(PcapReader&&) noexcept;
  PcapReader& operator=(PcapReader&&) noexcept;
  PcapReader(const PcapReader&) = delete;
  PcapReader& operator=(const PcapReader&) = delete;
  ~PcapReader();

  /// The next datagram passing the filter. No allocation in steady state.
  ReadStatus next(UdpDatagram& out);

  [[nodiscard]] const PcapCounters& counters() const;
  /// The last error (empty when none), naming the file.
  [[nodiscard]] const std::string& error() const;
  /// libpcap's link type (DLT_*) of the file.
  [[nodiscard]] int link_type() const;

 private:
  struct Impl;
  explicit PcapReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod::drivers::io
