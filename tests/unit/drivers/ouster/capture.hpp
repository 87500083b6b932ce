#pragma once
/// @file capture.hpp
/// Test helper: every UDP datagram of a recording, read with the product pcap reader
/// (liod::drivers::io::PcapReader, which also reassembles IPv4 fragments), copied out so tests can
/// index and replay them.

#include <cstdint>
#include <string>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"

namespace liod::test {

struct UdpPayload {
  std::uint16_t dst_port = 0;
  std::vector<std::uint8_t> bytes;
};

/// Payloads in capture order; empty when the file is missing or unreadable. A damaged file ends
/// the list at the damage (the tests then fail on their counts).
inline std::vector<UdpPayload> read_udp_payloads(const std::string& path) {
  std::vector<UdpPayload> out;
  auto reader = drivers::io::PcapReader::open(path);
  if (!reader) return out;
  drivers::io::UdpDatagram d;
  while (reader->next(d) == drivers::io::ReadStatus::kDatagram) {
    out.push_back(
        {d.destination_port, std::vector<std::uint8_t>(d.payload.begin(), d.payload.end())});
  }
  return out;
}

}  // namespace liod::test
