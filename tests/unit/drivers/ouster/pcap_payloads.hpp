#pragma once
/// @file pcap_payloads.hpp
/// TEST-ONLY: the UDP payloads of a classic (libpcap) capture of Ethernet/IPv4/UDP frames, enough
/// for the Ouster SDK's loopback test captures. IP fragments are skipped. Not a pcap reader: the
/// real one lives in drivers/io.

#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace liod::test {

struct UdpPayload {
  std::uint16_t dst_port = 0;
  std::vector<std::uint8_t> bytes;
};

/// Payloads in capture order; empty when the file is missing or not a little-endian classic pcap.
inline std::vector<UdpPayload> read_udp_payloads(const std::string& path) {
  constexpr std::size_t kGlobalHeader = 24;
  constexpr std::size_t kRecordHeader = 16;
  constexpr std::uint32_t kMagicUs = 0xA1B2C3D4U;
  constexpr std::uint32_t kMagicNs = 0xA1B23C4DU;
  constexpr std::size_t kEthernetHeader = 14;
  constexpr std::uint16_t kEtherTypeIpv4 = 0x0800;
  constexpr std::uint8_t kProtoUdp = 17;
  constexpr std::size_t kUdpHeader = 8;
  std::vector<UdpPayload> out;
  std::ifstream in(path, std::ios::binary);
  if (!in) return out;
  const std::vector<std::uint8_t> f((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
  auto u16be = [&](std::size_t o) { return static_cast<std::uint16_t>((f[o] << 8) | f[o + 1]); };
  auto u32le = [&](std::size_t o) {
    return static_cast<std::uint32_t>(f[o] | (f[o + 1] << 8) | (f[o + 2] << 16) |
                                      (static_cast<std::uint32_t>(f[o + 3]) << 24));
  };
  if (f.size() < kGlobalHeader) return out;
  const std::uint32_t magic = u32le(0);
  if (magic != kMagicUs && magic != kMagicNs) return out;
  std::size_t pos = kGlobalHeader;
  while (pos + kRecordHeader <= f.size()) {
    const std::size_t incl = u32le(pos + 8);
    const std::size_t rec = pos + kRecordHeader;
    pos = rec + incl;
    if (pos > f.size()) break;
    if (incl < kEthernetHeader + 20 || u16be(rec + 12) != kEtherTypeIpv4) continue;
    const std::size_t ip = rec + kEthernetHeader;
    const std::size_t ihl = static_cast<std::size_t>(f[ip] & 0x0F) * 4;
    const std::uint16_t frag = u16be(ip + 6);
    const bool fragment = (frag & 0x2000) != 0 || (frag & 0x1FFF) != 0;
    if (fragment || f[ip + 9] != kProtoUdp) continue;
    const std::size_t udp = ip + ihl;
    if (udp + kUdpHeader > pos) continue;
    const std::size_t udp_len = u16be(udp + 4);
    if (udp_len < kUdpHeader || udp + udp_len > pos) continue;
    UdpPayload p;
    p.dst_port = u16be(udp + 2);
    p.bytes.assign(f.begin() + static_cast<std::ptrdiff_t>(udp + kUdpHeader),
                   f.begin() + static_cast<std::ptrdiff_t>(udp + udp_len));
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace liod::test
