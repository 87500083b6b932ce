#include "liod/drivers/io/pcap_reader.hpp"

#include <pcap/pcap.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <utility>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::io {
namespace {

constexpr std::size_t kEthernetHeaderBytes = 14;
constexpr std::size_t kEthertypeOffset = 12;
constexpr std::size_t kVlanTagBytes = 4;
constexpr std::size_t kSllHeaderBytes = 16;
constexpr std::size_t kSllProtocolOffset = 14;
constexpr std::size_t kSll2HeaderBytes = 20;
constexpr std::size_t kSll2ProtocolOffset = 0;
constexpr std::uint16_t kEthertypeIpv4 = 0x0800;
constexpr std::uint16_t kEthertypeIpv6 = 0x86DD;
constexpr std::uint16_t kEthertypeVlan = 0x8100;
constexpr std::uint16_t kEthertypeQinQ = 0x88A8;
constexpr std::size_t kIpv4MinHeaderBytes = 20;
constexpr std::size_t kIpv6HeaderBytes = 40;
constexpr std::size_t kUdpHeaderBytes = 8;
constexpr std::uint8_t kProtocolUdp = 17;
constexpr std::uint8_t kIpv6HopByHop = 0;
constexpr std::uint8_t kIpv6Routing = 43;
constexpr std::uint8_t kIpv6DestinationOptions = 60;
constexpr std::uint16_t kIpv4MoreFragments = 0x2000;
constexpr std::uint16_t kIpv4FragmentOffsetMask = 0x1FFF;
constexpr std::size_t kFragmentUnitBytes = 8;
/// The largest IPv4 payload: a 65535-byte datagram less its minimal header (RFC 791).
constexpr std::size_t kMaxIpv4PayloadBytes = 65535 - kIpv4MinHeaderBytes;
constexpr std::size_t kFragmentBlocks =
    (kMaxIpv4PayloadBytes + kFragmentUnitBytes - 1) / kFragmentUnitBytes;
constexpr std::size_t kBitsPerWord = 64;
constexpr std::size_t kBitmapWords = (kFragmentBlocks + kBitsPerWord - 1) / kBitsPerWord;

/// One datagram being reassembled from its IPv4 fragments.
struct Reassembly {
  bool active = false;
  std::array<std::uint8_t, 4> source{};
  std::array<std::uint8_t, 4> destination{};
  std::uint16_t id = 0;
  std::uint8_t protocol = 0;
  std::uint64_t first_packet = 0;    ///< packets_read when its first fragment arrived
  std::size_t received_bytes = 0;    ///< payload bytes received so far (no overlaps allowed)
  std::optional<std::size_t> total;  ///< payload length, known once the last fragment arrived
  std::array<std::uint64_t, kBitmapWords> blocks{};  ///< received 8-byte units
  std::vector<std::uint8_t> data;                    ///< kMaxIpv4PayloadBytes, allocated once

  void reset() {
    active = false;
    received_bytes = 0;
    total.reset();
    blocks.fill(0);
  }
  [[nodiscard]] bool any_block(std::size_t first, std::size_t last) const {
    for (std::size_t b = first; b < last; ++b) {
      if ((blocks[b / kBitsPerWord] >> (b % kBitsPerWord)) & 1ULL) return true;
    }
    return false;
  }
  void set_blocks(std::size_t first, std::size_t last) {
    for (std::size_t b = first; b < last; ++b)
      blocks[b / kBitsPerWord] |= 1ULL << (b % kBitsPerWord);
  }
};

/// The network-layer packet of a link-layer frame, and its ethertype.
struct NetworkPacket {
  std::uint16_t ethertype = 0;
  Bytes bytes;
};

}  // namespace

struct PcapReader::Impl {
  std::string path;
  pcap_t* handle = nullptr;
  int link_type = 0;
  PcapFilter filter;
  PcapReaderOptions options;
  PcapCounters counters;
  std::string error;
  std::vector<Reassembly> slots;
  std::optional<ReadStatus> finished;

  ~Impl() {
    if (handle != nullptr) pcap_close(handle);
  }

  void drop_slot(Reassembly& slot) {
    if (slot.active) ++counters.incomplete_reassemblies;
    slot.reset();
  }

  void expire_stale() {
    for (Reassembly& slot : slots) {
      if (slot.active &&
          counters.packets_read - slot.first_packet > options.reassembly_timeout_packets) {
        drop_slot(slot);
      }
    }
  }

  /// The ethertype and network bytes of a frame; nullopt for unsupported link types (non_udp) or
  /// truncated link headers (malformed, counted here).
  std::optional<NetworkPacket> strip_link(Bytes frame, bool& malformed) {
    malformed = false;
    auto with_protocol = [&](std::size_t header,
                             std::size_t protocol_offset) -> std::optional<NetworkPacket> {
      if (frame.size() < header) {
        malformed = true;
        return std::nullopt;
      }
      return NetworkPacket{load_be<std::uint16_t>(frame.data() + protocol_offset),
                           frame.subspan(header)};
    };
    switch (link_type) {
      case DLT_EN10MB: {
        std::size_t offset = kEthertypeOffset;
        while (true) {
          if (frame.size() < offset + 2) {
            malformed = true;
            return std::nullopt;
          }
          const std::uint16_t type = load_be<std::uint16_t>(frame.data() + offset);
          if (type == kEthertypeVlan || type == kEthertypeQinQ) {
            offset += kVlanTagBytes;
            continue;
          }
          return NetworkPacket{type, frame.subspan(offset + 2)};
        }
      }
      case DLT_LINUX_SLL:
        return with_protocol(kSllHeaderBytes, kSllProtocolOffset);
      case DLT_LINUX_SLL2:
        return with_protocol(kSll2HeaderBytes, kSll2ProtocolOffset);
      case DLT_RAW:
      case DLT_IPV4:
      case DLT_IPV6: {
        if (frame.empty()) {
          malformed = true;
          return std::nullopt;
        }
        constexpr unsigned kVersionShift = 4;
        const unsigned version = frame[0] >> kVersionShift;
        constexpr unsigned kV4 = 4;
        return NetworkPacket{version == kV4 ? kEthertypeIpv4 : kEthertypeIpv6, frame};
      }
      default:
        return std::nullopt;
    }
  }

  /// Adds one UDP fragment; the reassembled payload (IP payload, starting with the UDP header)
  /// once complete, else an empty span.
  Bytes add_fragment(const std::uint8_t* src, const std::uint8_t* dst, std::uint16_t id,
                     std::uint8_t protocol, std::size_t offset, Bytes piece, bool more) {
    if (offset + piece.size() > kMaxIpv4PayloadBytes ||
        (more && piece.size() % kFragmentUnitBytes != 0) || (more && piece.empty())) {
      ++counters.malformed;
      return {};
    }
    Reassembly* slot = nullptr;
    for (Reassembly& s : slots) {
      if (s.active && s.id == id && s.protocol == protocol &&
          std::equal(s.source.begin(), s.source.end(), src) &&
          std::equal(s.destination.begin(), s.destination.end(), dst)) {
        slot = &s;
        break;
      }
    }
    const std::size_t first_block = offset / kFragmentUnitBytes;
    const std::size_t last_block =
        (offset + piece.size() + kFragmentUnitBytes - 1) / kFragmentUnitBytes;
    if (slot != nullptr) {
      const bool overlaps = slot->any_block(first_block, last_block);
      const bool bad_end = (!more && slot->total && *slot->total != offset + piece.size()) ||
                           (slot->total && offset + piece.size() > *slot->total) ||
                           (!more && offset + piece.size() < slot->received_bytes);
      if (overlaps || bad_end) {
        // A duplicate or conflicting fragment: the older set can no longer be trusted (it may be
        // a previous datagram that reused the id). Drop it and start over with this fragment.
        drop_slot(*slot);
      }
    }
    if (slot == nullptr || !slot->active) {
      if (slot == nullptr) {
        auto free_it =
            std::find_if(slots.begin(), slots.end(), [](const Reassembly& s) { return !s.active; });
        if (free_it == slots.end()) {
          free_it = std::min_element(slots.begin(), slots.end(),
                                     [](const Reassembly& a, const Reassembly& b) {
                                       return a.first_packet < b.first_packet;
                                     });
          drop_slot(*free_it);
        }
        slot = &*free_it;
      }
      slot->active = true;
      std::copy(src, src + 4, slot->source.begin());
      std::copy(dst, dst + 4, slot->destination.begin());
      slot->id = id;
      slot->protocol = protocol;
      slot->first_packet = counters.packets_read;
    }
    ++counters.fragments_received;
    std::copy(piece.begin(), piece.end(), slot->data.begin() + static_cast<std::ptrdiff_t>(offset));
    slot->set_blocks(first_block, last_block);
    slot->received_bytes += piece.size();
    if (!more) slot->total = offset + piece.size();
    if (slot->total && slot->received_bytes == *slot->total) {
      const Bytes whole(slot->data.data(), *slot->total);
      slot->reset();  // the bytes stay in place until this slot is reused by a later call
      ++counters.datagrams_reassembled;
      return whole;
    }
    return {};
  }

  /// Whether an IPv4 packet whose total length disagrees with the capture is still one whole UDP
  /// datagram: unfragmented, a valid header length, and a UDP length equal to the captured bytes
  /// after the IP header (not a truncated capture: then the UDP length exceeds them too).
  static bool udp_length_fits_capture(Bytes ip, std::size_t header, std::uint8_t protocol,
                                      bool fragment) {
    constexpr std::size_t kUdpLengthOffset = 4;
    if (fragment || protocol != kProtocolUdp || header < kIpv4MinHeaderBytes ||
        ip.size() < header + kUdpHeaderBytes) {
      return false;
    }
    return load_be<std::uint16_t>(ip.data() + header + kUdpLengthOffset) == ip.size() - header;
  }

  /// The UDP datagram of one frame, if any (counters updated for everything else).
  bool parse_frame(Bytes frame, StampNs stamp_ns, UdpDatagram& out) {
    bool malformed = false;
    const std::optional<NetworkPacket> net = strip_link(frame, malformed);
    if (!net) {
      ++(malformed ? counters.malformed : counters.non_udp);
      return false;
    }
    Bytes l4;
    IpAddress source;
    IpAddress destination;
    if (net->ethertype == kEthertypeIpv4) {
      if (!ipv4_payload(net->bytes, l4, source, destination)) return false;
    } else if (net->ethertype == kEthertypeIpv6) {
      if (!ipv6_payload(net->bytes, l4, source, destination)) return false;
    } else {
      ++counters.non_udp;
      return false;
    }
    return udp_datagram(l4, source, destination, stamp_ns, out);
  }

  /// The layer-4 bytes and addresses of an IPv4 packet carrying UDP, reassembled when it is the
  /// last fragment of a datagram; false otherwise (counters updated).
  bool ipv4_payload(Bytes ip, Bytes& l4, IpAddress& source, IpAddress& destination) {
    if (ip.size() < kIpv4MinHeaderBytes || (ip[0] >> 4) != 4) {
      ++counters.malformed;
      return false;
    }
    constexpr std::uint8_t kIhlMask = 0x0F;
    constexpr std::size_t kWordBytes = 4;
    const std::size_t header = static_cast<std::size_t>(ip[0] & kIhlMask) * kWordBytes;
    constexpr std::size_t kTotalLengthOffset = 2;
    constexpr std::size_t kIdOffset = 4;
    constexpr std::size_t kFlagsOffset = 6;
    constexpr std::size_t kProtocolOffset = 9;
    constexpr std::size_t kSourceOffset = 12;
    constexpr std::size_t kDestinationOffset = 16;
    std::size_t total = load_be<std::uint16_t>(ip.data() + kTotalLengthOffset);
    const std::uint8_t protocol = ip[kProtocolOffset];
    const std::uint16_t flags = load_be<std::uint16_t>(ip.data() + kFlagsOffset);
    const bool more = (flags & kIpv4MoreFragments) != 0;
    const std::size_t frag_offset = (flags & kIpv4FragmentOffsetMask) * kFragmentUnitBytes;
    if (header < kIpv4MinHeaderBytes || total < header || total > ip.size()) {
      if (!udp_length_fits_capture(ip, header, protocol, more || frag_offset != 0)) {
        ++counters.malformed;
        return false;
      }
      ++counters.ipv4_length_quirks;
      total = ip.size();
    }
    if (protocol != kProtocolUdp) {
      ++counters.non_udp;
      return false;
    }
    source.family = destination.family = IpAddress::Family::kV4;
    std::copy_n(ip.data() + kSourceOffset, 4, source.octets.begin());
    std::copy_n(ip.data() + kDestinationOffset, 4, destination.octets.begin());
    const Bytes body = ip.subspan(header, total - header);
    if (!more && frag_offset == 0) {
      l4 = body;
      return true;
    }
    l4 = add_fragment(ip.data() + kSourceOffset, ip.data() + kDestinationOffset,
                      load_be<std::uint16_t>(ip.data() + kIdOffset), protocol, frag_offset, body,
                      more);
    return !l4.empty();
  }

  /// The layer-4 bytes and addresses of an IPv6 packet carrying UDP (after any hop-by-hop,
  /// routing and destination-options headers); false otherwise (counters updated).
  bool ipv6_payload(Bytes ip, Bytes& l4, IpAddress& source, IpAddress& destination) {
    if (ip.size() < kIpv6HeaderBytes || (ip[0] >> 4) != 6) {
      ++counters.malformed;
      return false;
    }
    constexpr std::size_t kPayloadLengthOffset = 4;
    constexpr std::size_t kNextHeaderOffset = 6;
    constexpr std::size_t kSourceOffset = 8;
    constexpr std::size_t kDestinationOffset = 24;
    const std::size_t end =
        kIpv6HeaderBytes + load_be<std::uint16_t>(ip.data() + kPayloadLengthOffset);
    if (end > ip.size()) {
      ++counters.malformed;
      return false;
    }
    std::uint8_t next = ip[kNextHeaderOffset];
    std::size_t at = kIpv6HeaderBytes;
    while (next == kIpv6HopByHop || next == kIpv6Routing || next == kIpv6DestinationOptions) {
      constexpr std::size_t kExtensionUnitBytes = 8;
      if (at + 2 > end) {
        ++counters.malformed;
        return false;
      }
      const std::size_t length = (static_cast<std::size_t>(ip[at + 1]) + 1) * kExtensionUnitBytes;
      next = ip[at];
      at += length;
      if (at > end) {
        ++counters.malformed;
        return false;
      }
    }
    if (next != kProtocolUdp) {
      ++counters.non_udp;  // includes fragmented IPv6, which is not reassembled
      return false;
    }
    source.family = destination.family = IpAddress::Family::kV6;
    std::copy_n(ip.data() + kSourceOffset, 16, source.octets.begin());
    std::copy_n(ip.data() + kDestinationOffset, 16, destination.octets.begin());
    l4 = ip.subspan(at, end - at);
    return true;
  }

  /// The UDP datagram in `l4` if it is well formed and passes the filter (counters updated).
  bool udp_datagram(Bytes l4, const IpAddress& source, const IpAddress& destination,
                    StampNs stamp_ns, UdpDatagram& out) {
    constexpr std::size_t kLengthOffset = 4;
    if (l4.size() < kUdpHeaderBytes) {
      ++counters.malformed;
      return false;
    }
    const std::size_t udp_length = load_be<std::uint16_t>(l4.data() + kLengthOffset);
    if (udp_length < kUdpHeaderBytes || udp_length > l4.size()) {
      ++counters.malformed;
      return false;
    }
    const std::uint16_t source_port = load_be<std::uint16_t>(l4.data());
    const std::uint16_t destination_port = load_be<std::uint16_t>(l4.data() + 2);
    const bool port_ok = filter.destination_ports.empty() ||
                         std::find(filter.destination_ports.begin(), filter.destination_ports.end(),
                                   destination_port) != filter.destination_ports.end();
    const bool source_ok = !filter.source || *filter.source == source;
    if (!port_ok || !source_ok) {
      ++counters.filtered_out;
      return false;
    }
    out.capture_ns = stamp_ns;
    out.source = source;
    out.source_port = source_port;
    out.destination = destination;
    out.destination_port = destination_port;
    out.payload = l4.subspan(kUdpHeaderBytes, udp_length - kUdpHeaderBytes);
    ++counters.datagrams_returned;
    return true;
  }
};

std::expected<PcapReader, std::string> PcapReader::open(const std::string& path, PcapFilter filter,
                                                        PcapReaderOptions options) {
  char errbuf[PCAP_ERRBUF_SIZE] = {};
  pcap_t* handle =
      pcap_open_offline_with_tstamp_precision(path.c_str(), PCAP_TSTAMP_PRECISION_NANO, errbuf);
  if (handle == nullptr) {
    return std::unexpected("cannot open recording '" + path + "': " + errbuf);
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->handle = handle;
  impl->link_type = pcap_datalink(handle);
  impl->filter = std::move(filter);
  impl->options = options;
  impl->slots.resize(std::max<std::size_t>(options.max_reassemblies, 1));
  for (Reassembly& slot : impl->slots) slot.data.resize(kMaxIpv4PayloadBytes);
  return PcapReader(std::move(impl));
}

PcapReader::PcapReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PcapReader::PcapReader(PcapReader&&) noexcept = default;
PcapReader& PcapReader::operator=(PcapReader&&) noexcept = default;
PcapReader::~PcapReader() = default;

ReadStatus PcapReader::next(UdpDatagram& out) {
  Impl& s = *impl_;
  if (s.finished) return *s.finished;
  while (true) {
    pcap_pkthdr* header = nullptr;
    const std::uint8_t* data = nullptr;
    const int rc = pcap_next_ex(s.handle, &header, &data);
    if (rc == PCAP_ERROR_BREAK) {
      for (Reassembly& slot : s.slots) s.drop_slot(slot);
      s.finished = ReadStatus::kEnd;
      return ReadStatus::kEnd;
    }
    if (rc != 1) {
      s.error = "damaged recording '" + s.path + "' after " +
                std::to_string(s.counters.packets_read) + " packets: " + pcap_geterr(s.handle);
      for (Reassembly& slot : s.slots) s.drop_slot(slot);
      s.finished = ReadStatus::kError;
      return ReadStatus::kError;
    }
    ++s.counters.packets_read;
    s.expire_stale();
    // With PCAP_TSTAMP_PRECISION_NANO, tv_usec holds nanoseconds for pcap-us, pcap-ns and pcapng.
    const StampNs stamp_ns = static_cast<StampNs>(header->ts.tv_sec) * kNsPerSecond +
                             static_cast<StampNs>(header->ts.tv_usec);
    if (s.parse_frame(Bytes(data, header->caplen), stamp_ns, out)) return ReadStatus::kDatagram;
  }
}

const PcapCounters& PcapReader::counters() const {
  return impl_->counters;
}
const std::string& PcapReader::error() const {
  return impl_->error;
}
int PcapReader::link_type() const {
  return impl_->link_type;
}

}  // namespace liod::drivers::io
