#pragma once
/// @file pcap_payloads.hpp
/// TEST-ONLY: UDP payloads of a classic pcap file (us or ns magic, Ethernet/IPv4/UDP). Just
/// enough for the test captures; the product pcap reader lives in drivers/io.

#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "liod/drivers/bytes.hpp"

namespace liod::test {

struct UdpPayload {
  std::int64_t pcap_ns = 0;  ///< record timestamp [ns since epoch]
  std::uint16_t dst_port = 0;
  std::vector<std::uint8_t> data;
};

/// All UDP payloads of `path` in file order; empty when the file is missing or not a pcap.
inline std::vector<UdpPayload> read_udp_payloads(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)),
                                       std::istreambuf_iterator<char>());
  const drivers::Bytes bytes(file);
  std::vector<UdpPayload> out;
  std::uint32_t magic = 0;
  if (!drivers::read_le(bytes, 0, magic)) return out;
  const bool nanos = magic == 0xA1B23C4DU;
  if (!nanos && magic != 0xA1B2C3D4U) return out;
  constexpr std::size_t kGlobalHeader = 24, kRecordHeader = 16, kEthernet = 14;
  std::size_t off = kGlobalHeader;
  while (off + kRecordHeader <= bytes.size()) {
    std::uint32_t sec = 0, frac = 0, incl = 0;
    (void)drivers::read_le(bytes, off, sec);
    (void)drivers::read_le(bytes, off + 4, frac);
    (void)drivers::read_le(bytes, off + 8, incl);
    const std::size_t rec = off + kRecordHeader;
    off = rec + incl;
    if (off > bytes.size()) break;
    if (incl < kEthernet + 20 + 8) continue;
    const std::uint8_t* f = bytes.data() + rec;
    if (f[12] != 0x08 || f[13] != 0x00) continue;  // IPv4 only
    const std::uint8_t* ip = f + kEthernet;
    const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
    if (ip[9] != 17 || kEthernet + ihl + 8 > incl) continue;  // UDP only
    const std::uint8_t* udp = ip + ihl;
    const std::size_t udp_len = static_cast<std::size_t>(udp[4] << 8 | udp[5]);
    const std::size_t avail = incl - kEthernet - ihl;
    if (udp_len < 8 || udp_len > avail) continue;
    UdpPayload p;
    p.pcap_ns = static_cast<std::int64_t>(sec) * 1'000'000'000 +
                static_cast<std::int64_t>(frac) * (nanos ? 1 : 1000);
    p.dst_port = static_cast<std::uint16_t>(udp[2] << 8 | udp[3]);
    p.data.assign(udp + 8, udp + udp_len);
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace liod::test
