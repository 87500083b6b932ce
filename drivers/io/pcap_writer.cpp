#include "liod/drivers/io/pcap_writer.hpp"

#include <pcap/pcap.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>
#include <vector>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::io {
namespace {

constexpr std::size_t kEthernetHeaderBytes = 14;
constexpr std::size_t kMacBytes = 6;
constexpr std::uint16_t kEthertypeIpv4 = 0x0800;
constexpr std::size_t kIpv4HeaderBytes = 20;
constexpr std::uint8_t kIpv4VersionIhl = 0x45;  // version 4, 5 words of header
constexpr std::size_t kUdpHeaderBytes = 8;
constexpr std::uint8_t kProtocolUdp = 17;
constexpr std::uint16_t kIpv4MoreFragments = 0x2000;
constexpr std::size_t kFragmentUnitBytes = 8;
constexpr std::size_t kMaxIpv4Bytes = 65535;
/// The largest UDP payload over IPv4: 65535 less the IPv4 and UDP headers.
constexpr std::size_t kMaxUdpPayloadBytes = kMaxIpv4Bytes - kIpv4HeaderBytes - kUdpHeaderBytes;
/// RFC 791: every host must accept 68-byte packets, so no link has a smaller MTU.
constexpr std::size_t kMinMtuBytes = 68;
constexpr int kSnapLenBytes = 262144;

/// The 32-bit running one's-complement sum of big-endian 16-bit words (RFC 1071 section 4.1); an
/// odd trailing byte is padded with zero.
std::uint32_t sum_be16(const std::uint8_t* p, std::size_t n, std::uint32_t sum) {
  for (std::size_t i = 0; i + 1 < n; i += 2) {
    sum += (static_cast<std::uint32_t>(p[i]) << 8) | p[i + 1];
  }
  if (n % 2 == 1) sum += static_cast<std::uint32_t>(p[n - 1]) << 8;
  return sum;
}

std::uint16_t fold_complement(std::uint32_t sum) {
  while ((sum >> 16) != 0) sum = (sum & 0xFFFF) + (sum >> 16);
  return static_cast<std::uint16_t>(~sum & 0xFFFF);
}

bool is_multicast_v4(const IpAddress& a) {
  return (a.octets[0] & 0xF0) == 0xE0;
}

}  // namespace

struct PcapWriter::Impl {
  std::string path;
  PcapWriterOptions options;
  pcap_t* dead = nullptr;
  pcap_dumper_t* dumper = nullptr;
  PcapWriterCounters counters;
  std::uint16_t next_id = 1;
  std::vector<std::uint8_t> udp;    ///< UDP header + payload of the datagram being written
  std::vector<std::uint8_t> frame;  ///< one Ethernet frame

  ~Impl() {
    if (dumper != nullptr) pcap_dump_close(dumper);
    if (dead != nullptr) pcap_close(dead);
  }

  std::expected<void, std::string> check_stream() {
    FILE* f = pcap_dump_file(dumper);
    if (f != nullptr && std::ferror(f) != 0) {
      return std::unexpected("pcap writer: writing '" + path + "' failed: " + std::strerror(errno));
    }
    return {};
  }

  /// Appends one Ethernet + IPv4 frame carrying `data` at fragment offset `offset_bytes`.
  void dump_frame(const UdpDatagram& d, const std::array<std::uint8_t, kMacBytes>& dst_mac,
                  std::uint16_t id, std::size_t offset_bytes, bool more, const std::uint8_t* data,
                  std::size_t n, const pcap_pkthdr& header_template) {
    const std::size_t ip_total = kIpv4HeaderBytes + n;
    frame.resize(kEthernetHeaderBytes + ip_total);
    std::uint8_t* f = frame.data();
    std::copy(dst_mac.begin(), dst_mac.end(), f);
    std::copy(options.source_mac.begin(), options.source_mac.end(), f + kMacBytes);
    store_be<std::uint16_t>(f + 2 * kMacBytes, kEthertypeIpv4);
    std::uint8_t* ip = f + kEthernetHeaderBytes;
    ip[0] = kIpv4VersionIhl;
    ip[1] = 0;  // DSCP/ECN
    store_be<std::uint16_t>(ip + 2, static_cast<std::uint16_t>(ip_total));
    store_be<std::uint16_t>(ip + 4, id);
    store_be<std::uint16_t>(ip + 6,
                            static_cast<std::uint16_t>((more ? kIpv4MoreFragments : 0) |
                                                       (offset_bytes / kFragmentUnitBytes)));
    ip[8] = options.ttl;
    ip[9] = kProtocolUdp;
    store_be<std::uint16_t>(ip + 10, 0);
    std::copy_n(d.source.octets.begin(), 4, ip + 12);
    std::copy_n(d.destination.octets.begin(), 4, ip + 16);
    store_be<std::uint16_t>(ip + 10, fold_complement(sum_be16(ip, kIpv4HeaderBytes, 0)));
    std::memcpy(ip + kIpv4HeaderBytes, data, n);
    pcap_pkthdr h = header_template;
    h.caplen = static_cast<bpf_u_int32>(frame.size());
    h.len = h.caplen;
    pcap_dump(reinterpret_cast<u_char*>(dumper), &h, frame.data());
    ++counters.frames_written;
  }
};

PcapWriter::PcapWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PcapWriter::PcapWriter(PcapWriter&&) noexcept = default;
PcapWriter& PcapWriter::operator=(PcapWriter&&) noexcept = default;
PcapWriter::~PcapWriter() = default;

std::expected<PcapWriter, std::string> PcapWriter::create(const std::string& path,
                                                          PcapWriterOptions options) {
  if (options.mtu_bytes < kMinMtuBytes || options.mtu_bytes > kMaxIpv4Bytes) {
    return std::unexpected("pcap writer: '" + path + "': mtu_bytes " +
                           std::to_string(options.mtu_bytes) + " outside [68, 65535]");
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->options = options;
  impl->dead =
      pcap_open_dead_with_tstamp_precision(DLT_EN10MB, kSnapLenBytes, PCAP_TSTAMP_PRECISION_NANO);
  if (impl->dead == nullptr) {
    return std::unexpected("pcap writer: '" + path + "': pcap_open_dead failed");
  }
  impl->dumper = pcap_dump_open(impl->dead, path.c_str());
  if (impl->dumper == nullptr) {
    return std::unexpected("pcap writer: cannot create '" + path + "': " + pcap_geterr(impl->dead));
  }
  impl->udp.reserve(kMaxIpv4Bytes);
  impl->frame.reserve(kEthernetHeaderBytes + kMaxIpv4Bytes);
  return PcapWriter(std::move(impl));
}

std::expected<void, std::string> PcapWriter::write(const UdpDatagram& datagram) {
  Impl& s = *impl_;
  if (s.dumper == nullptr) {
    return std::unexpected("pcap writer: '" + s.path + "' is closed");
  }
  if (datagram.source.family != IpAddress::Family::kV4 ||
      datagram.destination.family != IpAddress::Family::kV4) {
    return std::unexpected("pcap writer: '" + s.path + "': only IPv4 datagrams, not " +
                           datagram.source.to_string() + " -> " + datagram.destination.to_string());
  }
  if (datagram.payload.size() > kMaxUdpPayloadBytes) {
    return std::unexpected("pcap writer: '" + s.path + "': UDP payload of " +
                           std::to_string(datagram.payload.size()) +
                           " bytes exceeds the IPv4 maximum of 65507");
  }
  if (datagram.capture_ns < 0) {
    return std::unexpected("pcap writer: '" + s.path + "': negative capture stamp " +
                           std::to_string(datagram.capture_ns) + " ns");
  }

  // UDP header and checksum over the pseudo header (RFC 768).
  const std::size_t udp_len = kUdpHeaderBytes + datagram.payload.size();
  s.udp.resize(udp_len);
  std::uint8_t* u = s.udp.data();
  store_be<std::uint16_t>(u, datagram.source_port);
  store_be<std::uint16_t>(u + 2, datagram.destination_port);
  store_be<std::uint16_t>(u + 4, static_cast<std::uint16_t>(udp_len));
  store_be<std::uint16_t>(u + 6, 0);
  if (!datagram.payload.empty()) {
    std::memcpy(u + kUdpHeaderBytes, datagram.payload.data(), datagram.payload.size());
  }
  std::uint32_t sum = sum_be16(datagram.source.octets.data(), 4, 0);
  sum = sum_be16(datagram.destination.octets.data(), 4, sum);
  sum += kProtocolUdp;
  sum += static_cast<std::uint32_t>(udp_len);
  std::uint16_t udp_checksum = fold_complement(sum_be16(u, udp_len, sum));
  if (udp_checksum == 0) udp_checksum = 0xFFFF;  // 0 means "no checksum" (RFC 768)
  store_be<std::uint16_t>(u + 6, udp_checksum);

  std::array<std::uint8_t, kMacBytes> dst_mac = s.options.destination_mac;
  if (is_multicast_v4(datagram.destination)) {
    dst_mac = {0x01,
               0x00,
               0x5E,
               static_cast<std::uint8_t>(datagram.destination.octets[1] & 0x7F),
               datagram.destination.octets[2],
               datagram.destination.octets[3]};
  }

  pcap_pkthdr header{};
  header.ts.tv_sec = static_cast<decltype(header.ts.tv_sec)>(datagram.capture_ns / kNsPerSecond);
  // In a nanosecond-precision file libpcap's tv_usec field carries nanoseconds.
  header.ts.tv_usec = static_cast<decltype(header.ts.tv_usec)>(datagram.capture_ns % kNsPerSecond);

  const std::uint16_t id = s.next_id++;
  const std::size_t max_data = s.options.mtu_bytes - kIpv4HeaderBytes;
  if (udp_len <= max_data) {
    s.dump_frame(datagram, dst_mac, id, 0, false, u, udp_len, header);
  } else {
    const std::size_t chunk = max_data / kFragmentUnitBytes * kFragmentUnitBytes;
    for (std::size_t offset = 0; offset < udp_len; offset += chunk) {
      const std::size_t n = std::min(chunk, udp_len - offset);
      s.dump_frame(datagram, dst_mac, id, offset, offset + n < udp_len, u + offset, n, header);
    }
    ++s.counters.datagrams_fragmented;
  }
  ++s.counters.datagrams_written;
  return s.check_stream();
}

std::expected<void, std::string> PcapWriter::flush() {
  Impl& s = *impl_;
  if (s.dumper == nullptr) return {};
  if (pcap_dump_flush(s.dumper) != 0) {
    return std::unexpected("pcap writer: flushing '" + s.path +
                           "' failed: " + std::strerror(errno));
  }
  return s.check_stream();
}

std::expected<void, std::string> PcapWriter::close() {
  Impl& s = *impl_;
  if (s.dumper == nullptr) return {};
  auto flushed = flush();
  pcap_dump_close(s.dumper);
  s.dumper = nullptr;
  return flushed;
}

const PcapWriterCounters& PcapWriter::counters() const {
  return impl_->counters;
}

}  // namespace liod::drivers::io
