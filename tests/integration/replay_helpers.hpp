#pragma once
/// @file replay_helpers.hpp
/// Test helper: a recording's datagrams to one UDP port sent to a daemon's port at the recorded
/// pace (liod's own replayer), for tests that feed a daemon a liod-sim pcap.

#include <cstdint>
#include <filesystem>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_replayer.hpp"

namespace liod::test_support {

/// Sends the datagrams of `pcap` addressed to `recorded` to 127.0.0.1:`to`; returns when done (or
/// at once when the file cannot be read).
inline void replay_recorded_port(const std::filesystem::path& pcap, std::uint16_t recorded,
                                 std::uint16_t to) {
  drivers::io::PcapFilter f;
  f.destination_ports = {recorded};
  auto r = drivers::io::PcapReader::open(pcap.string(), f);
  if (!r) return;
  drivers::io::ReplayOptions o;
  o.port = to;
  (void)drivers::io::replay_udp(*r, o);
}

}  // namespace liod::test_support
