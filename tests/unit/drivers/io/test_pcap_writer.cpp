#include <gtest/gtest.h>
#include <pcap/pcap.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/pcap_writer.hpp"

namespace {

using liod::drivers::io::IpAddress;
using liod::drivers::io::PcapReader;
using liod::drivers::io::PcapWriter;
using liod::drivers::io::PcapWriterOptions;
using liod::drivers::io::ReadStatus;
using liod::drivers::io::UdpDatagram;
using ByteVec = std::vector<std::uint8_t>;

/// Size of an Ouster OS-x-128 LEGACY lidar packet (16 columns x (16 + 128 x 12 + 4) bytes).
constexpr std::size_t kOuster128PacketBytes = 16 * (16 + 128 * 12 + 4);

ByteVec random_payload(std::size_t n, std::mt19937& rng) {
  ByteVec p(n);
  std::uniform_int_distribution<int> byte(0, 255);
  for (auto& b : p) b = static_cast<std::uint8_t>(byte(rng));
  return p;
}

struct Sent {
  liod::StampNs capture_ns;
  IpAddress source;
  std::uint16_t source_port;
  IpAddress destination;
  std::uint16_t destination_port;
  ByteVec payload;
};

UdpDatagram view(const Sent& s) {
  UdpDatagram d;
  d.capture_ns = s.capture_ns;
  d.source = s.source;
  d.source_port = s.source_port;
  d.destination = s.destination;
  d.destination_port = s.destination_port;
  d.payload = s.payload;
  return d;
}

std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

/// One's-complement sum of 16-bit words, folded (RFC 1071), computed independently of the writer.
std::uint32_t folded_sum(const std::uint8_t* p, std::size_t n, std::uint32_t sum = 0) {
  for (std::size_t i = 0; i < n; i += 2) {
    const std::uint32_t hi = p[i];
    const std::uint32_t lo = i + 1 < n ? p[i + 1] : 0;
    sum += (hi << 8) | lo;
  }
  while (sum > 0xFFFF) sum = (sum & 0xFFFF) + (sum >> 16);
  return sum;
}

/// Raw frames of a pcap file, read with libpcap directly.
struct RawFrame {
  liod::StampNs stamp_ns;
  ByteVec bytes;
  std::uint32_t wire_len;
};

std::vector<RawFrame> raw_frames(const std::string& path, int* link_type = nullptr) {
  char err[PCAP_ERRBUF_SIZE];
  pcap_t* p =
      pcap_open_offline_with_tstamp_precision(path.c_str(), PCAP_TSTAMP_PRECISION_NANO, err);
  EXPECT_NE(p, nullptr) << err;
  std::vector<RawFrame> out;
  if (p == nullptr) return out;
  if (link_type != nullptr) *link_type = pcap_datalink(p);
  pcap_pkthdr* h = nullptr;
  const u_char* data = nullptr;
  while (pcap_next_ex(p, &h, &data) == 1) {
    out.push_back({static_cast<liod::StampNs>(h->ts.tv_sec) * 1'000'000'000 + h->ts.tv_usec,
                   ByteVec(data, data + h->caplen), h->len});
  }
  pcap_close(p);
  return out;
}

std::vector<Sent> write_mixed(const std::string& path, const PcapWriterOptions& options,
                              std::uint64_t* fragmented) {
  std::mt19937 rng(7);
  std::vector<Sent> sent;
  const IpAddress sensor = IpAddress::v4(169, 254, 10, 11);
  const IpAddress host = IpAddress::v4(169, 254, 10, 1);
  const std::vector<std::size_t> sizes = {
      0, 1, 48, 1206, 1472, 1473, 8448, kOuster128PacketBytes, 65507};
  liod::StampNs t = 1'700'000'000LL * 1'000'000'000 + 123'456'789;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    sent.push_back({t, sensor, 7502, host, static_cast<std::uint16_t>(i % 2 ? 7503 : 7502),
                    random_payload(sizes[i], rng)});
    t += 781'250 + static_cast<liod::StampNs>(i);
  }
  sent.push_back({t, sensor, 2368, IpAddress::v4(239, 1, 2, 3), 2368, random_payload(1206, rng)});
  auto writer = PcapWriter::create(path, options);
  EXPECT_TRUE(writer.has_value()) << writer.error();
  if (!writer) return sent;
  for (const Sent& s : sent) {
    auto ok = writer->write(view(s));
    EXPECT_TRUE(ok.has_value()) << ok.error();
  }
  EXPECT_EQ(writer->counters().datagrams_written, sent.size());
  if (fragmented != nullptr) *fragmented = writer->counters().datagrams_fragmented;
  EXPECT_TRUE(writer->close().has_value());
  return sent;
}

void expect_reads_back(const std::string& path, const std::vector<Sent>& sent) {
  // At a 68-byte MTU a 65507-byte datagram spans 1366 fragments, beyond the default timeout.
  liod::drivers::io::PcapReaderOptions options;
  options.reassembly_timeout_packets = 4096;
  auto reader = PcapReader::open(path, {}, options);
  ASSERT_TRUE(reader.has_value()) << reader.error();
  UdpDatagram d;
  std::size_t i = 0;
  while (reader->next(d) == ReadStatus::kDatagram) {
    ASSERT_LT(i, sent.size());
    EXPECT_EQ(d.capture_ns, sent[i].capture_ns) << i;
    EXPECT_EQ(d.source, sent[i].source);
    EXPECT_EQ(d.destination, sent[i].destination);
    EXPECT_EQ(d.source_port, sent[i].source_port);
    EXPECT_EQ(d.destination_port, sent[i].destination_port);
    EXPECT_EQ(ByteVec(d.payload.begin(), d.payload.end()), sent[i].payload) << i;
    ++i;
  }
  EXPECT_EQ(i, sent.size());
  EXPECT_EQ(reader->counters().malformed, 0u);
  EXPECT_EQ(reader->counters().incomplete_reassemblies, 0u);
  EXPECT_EQ(reader->link_type(), DLT_EN10MB);
}

/// Checks every frame's Ethernet/IPv4/UDP headers independently of the writer.
void expect_well_formed(const std::string& path, std::size_t mtu, std::size_t datagrams) {
  int link = -1;
  const std::vector<RawFrame> frames = raw_frames(path, &link);
  EXPECT_EQ(link, DLT_EN10MB);
  std::size_t last_fragments = 0;
  std::size_t expected_offset = 0;
  for (const RawFrame& f : frames) {
    ASSERT_GE(f.bytes.size(), 34u);
    EXPECT_EQ(f.wire_len, f.bytes.size());
    EXPECT_EQ(be16(&f.bytes[12]), 0x0800);
    const std::uint8_t* ip = &f.bytes[14];
    EXPECT_EQ(ip[0], 0x45);
    const std::size_t total = be16(ip + 2);
    EXPECT_EQ(total, f.bytes.size() - 14);
    EXPECT_LE(total, mtu);
    EXPECT_EQ(folded_sum(ip, 20), 0xFFFFu) << "IPv4 header checksum";
    EXPECT_EQ(ip[9], 17);
    const std::uint16_t flags = be16(ip + 6);
    const bool more = (flags & 0x2000) != 0;
    const std::size_t offset = (flags & 0x1FFF) * 8u;
    EXPECT_EQ(offset, expected_offset);
    if (more) {
      EXPECT_EQ((total - 20) % 8, 0u);
    }
    if (offset == 0) {
      const std::uint8_t* udp = ip + 20;
      const std::size_t udp_len = be16(udp + 4);
      if (!more) {
        EXPECT_EQ(udp_len, total - 20);
        // UDP checksum over the pseudo header + datagram sums to 0xFFFF (RFC 768).
        std::uint32_t s = folded_sum(ip + 12, 8);
        s += 17 + static_cast<std::uint32_t>(udp_len);
        EXPECT_EQ(folded_sum(udp, udp_len, s), 0xFFFFu);
      }
      const std::uint8_t* dst = ip + 16;
      if ((dst[0] & 0xF0) == 0xE0) {
        EXPECT_EQ(f.bytes[0], 0x01);
        EXPECT_EQ(f.bytes[1], 0x00);
        EXPECT_EQ(f.bytes[2], 0x5E);
        EXPECT_EQ(f.bytes[5], dst[3]);
      }
    }
    expected_offset = more ? offset + total - 20 : 0;
    if (!more) ++last_fragments;
  }
  EXPECT_EQ(last_fragments, datagrams);
}

TEST(PcapWriter, RoundTripThroughPcapReaderWithFragments) {
  const std::string path = testing::TempDir() + "/pcap_writer_round_trip.pcap";
  std::uint64_t fragmented = 0;
  const std::vector<Sent> sent = write_mixed(path, {}, &fragmented);
  // Over 1472 bytes of payload (1500 - 20 - 8) needs fragments: 1473, 8448, 24832, 65507.
  EXPECT_EQ(fragmented, 4u);
  expect_reads_back(path, sent);
  expect_well_formed(path, 1500, sent.size());
  // The 128-beam packet spans ceil((24832 + 8) / 1480) frames.
  const std::vector<RawFrame> frames = raw_frames(path);
  std::size_t expected_frames = 0;
  for (const Sent& s : sent) expected_frames += (s.payload.size() + 8 + 1479) / 1480;
  EXPECT_EQ(frames.size(), expected_frames);
}

TEST(PcapWriter, SmallMtuAndJumboMtu) {
  for (const std::size_t mtu : {std::size_t{68}, std::size_t{576}, std::size_t{9000}}) {
    const std::string path =
        testing::TempDir() + "/pcap_writer_mtu_" + std::to_string(mtu) + ".pcap";
    PcapWriterOptions options;
    options.mtu_bytes = mtu;
    std::uint64_t fragmented = 0;
    const std::vector<Sent> sent = write_mixed(path, options, &fragmented);
    expect_reads_back(path, sent);
    expect_well_formed(path, mtu, sent.size());
    std::uint64_t need = 0;
    for (const Sent& s : sent) need += s.payload.size() + 8 + 20 > mtu ? 1 : 0;
    EXPECT_EQ(fragmented, need) << mtu;
  }
}

TEST(PcapWriter, ErrorsNameTheReason) {
  const auto bad_dir = PcapWriter::create("/nonexistent-dir/x.pcap");
  ASSERT_FALSE(bad_dir.has_value());
  EXPECT_NE(bad_dir.error().find("/nonexistent-dir/x.pcap"), std::string::npos);

  PcapWriterOptions tiny;
  tiny.mtu_bytes = 40;
  const auto bad_mtu = PcapWriter::create(testing::TempDir() + "/m.pcap", tiny);
  ASSERT_FALSE(bad_mtu.has_value());
  EXPECT_NE(bad_mtu.error().find("mtu"), std::string::npos);

  const std::string path = testing::TempDir() + "/pcap_writer_errors.pcap";
  auto writer = PcapWriter::create(path);
  ASSERT_TRUE(writer.has_value());
  ByteVec big(65508, 1);
  UdpDatagram d;
  d.source = IpAddress::v4(10, 0, 0, 1);
  d.destination = IpAddress::v4(10, 0, 0, 2);
  d.payload = big;
  const auto too_big = writer->write(d);
  ASSERT_FALSE(too_big.has_value());
  EXPECT_NE(too_big.error().find("65508"), std::string::npos);

  auto v6 = IpAddress::parse("fe80::1");
  ASSERT_TRUE(v6.has_value());
  d.payload = liod::drivers::Bytes(big.data(), 10);
  d.source = *v6;
  EXPECT_FALSE(writer->write(d).has_value());
  d.source = IpAddress::v4(10, 0, 0, 1);
  d.capture_ns = -1;
  EXPECT_FALSE(writer->write(d).has_value());
  d.capture_ns = 5;
  EXPECT_TRUE(writer->write(d).has_value());
  EXPECT_TRUE(writer->close().has_value());
  EXPECT_FALSE(writer->write(d).has_value());
  EXPECT_TRUE(writer->close().has_value());
  // Only the one valid datagram reached the file.
  EXPECT_EQ(writer->counters().datagrams_written, 1u);
  EXPECT_EQ(raw_frames(path).size(), 1u);
}

TEST(PcapWriter, MovedWriterKeepsWriting) {
  const std::string path = testing::TempDir() + "/pcap_writer_moved.pcap";
  auto created = PcapWriter::create(path);
  ASSERT_TRUE(created.has_value());
  PcapWriter writer = std::move(*created);
  ByteVec payload(100, 0x5A);
  UdpDatagram d;
  d.source = IpAddress::v4(127, 0, 0, 1);
  d.destination = IpAddress::v4(127, 0, 0, 1);
  d.destination_port = 2368;
  d.capture_ns = 42;
  d.payload = payload;
  ASSERT_TRUE(writer.write(d).has_value());
  ASSERT_TRUE(writer.close().has_value());
  const std::vector<RawFrame> frames = raw_frames(path);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].stamp_ns, 42);
  EXPECT_EQ(frames[0].bytes.size(), 14u + 20u + 8u + 100u);
}

}  // namespace
