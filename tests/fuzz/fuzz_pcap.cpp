/// @file fuzz_pcap.cpp
/// PcapReader on arbitrary file bytes: the input is written to a temporary file and read to the
/// end (or to its first error) twice, without a filter and with a port filter and small
/// reassembly bounds. Checks the reader's documented packet accounting at the end of the file.

#include <cstdio>
#include <string>

#include "fuzz_common.hpp"
#include "liod/drivers/io/pcap_reader.hpp"

namespace io = liod::drivers::io;
using liod::fuzz::check;

namespace {

void read_all(const std::string& path, io::PcapFilter filter, io::PcapReaderOptions options) {
  auto reader = io::PcapReader::open(path, std::move(filter), options);
  if (!reader) {
    check(!reader.error().empty(), "pcap: open error has a message");
    return;
  }
  io::UdpDatagram datagram;
  for (;;) {
    const io::ReadStatus status = reader->next(datagram);
    if (status == io::ReadStatus::kDatagram) continue;
    if (status == io::ReadStatus::kError) {
      check(!reader->error().empty(), "pcap: kError comes with a message");
      return;
    }
    break;
  }
  const io::PcapCounters& c = reader->counters();
  check(c.packets_read + c.datagrams_reassembled ==
            c.datagrams_returned + c.non_udp + c.filtered_out + c.malformed + c.fragments_received,
        "pcap: packets_read == returned + non_udp + filtered_out + malformed + fragments - "
        "reassembled at the end of the file");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = liod::fuzz::write_temp_input("pcap", ".pcap", data, size);

  read_all(path, {}, {});
  io::PcapFilter filter;
  filter.destination_ports = {7502, 2368};
  io::PcapReaderOptions small;
  small.max_reassemblies = 1;
  small.reassembly_timeout_packets = 2;
  read_all(path, filter, small);
  return 0;
}
