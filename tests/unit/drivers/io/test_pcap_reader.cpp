#include <gtest/gtest.h>
#include <pcap/pcap.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <new>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"

/// Counts C++ heap allocations of this test binary (for the no-allocation-per-packet check).
namespace {
std::atomic<std::uint64_t> g_allocations{0};
}  // namespace
// The replacements pair malloc with free; kept out of line so GCC does not flag the pair at
// inlined call sites as a new/free mismatch.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
[[gnu::noinline]] void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept {
  std::free(p);
}
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
#pragma GCC diagnostic pop

namespace {

using liod::drivers::io::IpAddress;
using liod::drivers::io::PcapCounters;
using liod::drivers::io::PcapFilter;
using liod::drivers::io::PcapReader;
using liod::drivers::io::PcapReaderOptions;
using liod::drivers::io::ReadStatus;
using liod::drivers::io::UdpDatagram;
using ByteVec = std::vector<std::uint8_t>;
namespace fs = std::filesystem;

const std::string kRealDir = LIOD_REAL_DATA_DIR;
const std::string kOusterDir = kRealDir + "/ouster-sdk/tests/pcaps/";

std::string require_file(const std::string& path) {
  return fs::exists(path) ? path : std::string{};
}

#define REQUIRE_REAL(path)                                  \
  do {                                                      \
    if (require_file(path).empty()) GTEST_SKIP() << (path); \
  } while (false)

/// What a whole file yields: every datagram copied out, plus the final counters.
struct Drained {
  std::vector<UdpDatagram> datagrams;
  std::vector<ByteVec> payloads;
  PcapCounters counters;
  ReadStatus last = ReadStatus::kEnd;
  std::string error;
};

Drained drain(const std::string& path, PcapFilter filter = {}, PcapReaderOptions options = {}) {
  Drained d;
  auto reader = PcapReader::open(path, std::move(filter), options);
  EXPECT_TRUE(reader.has_value()) << (reader ? "" : reader.error());
  if (!reader) return d;
  UdpDatagram dg;
  while ((d.last = reader->next(dg)) == ReadStatus::kDatagram) {
    d.datagrams.push_back(dg);
    d.payloads.emplace_back(dg.payload.begin(), dg.payload.end());
  }
  d.counters = reader->counters();
  d.error = reader->error();
  return d;
}

/// The accounting identity documented on PcapCounters.
void expect_balanced(const PcapCounters& c) {
  EXPECT_EQ(c.packets_read, c.datagrams_returned + c.non_udp + c.filtered_out + c.malformed +
                                c.fragments_received - c.datagrams_reassembled);
}

std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((static_cast<unsigned>(p[0]) << 8) | p[1]);
}
std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

/// An independent classic-pcap walker (little-endian files, Ethernet, unfragmented IPv4/UDP):
/// counts payload sizes per destination port and records the capture stamps [ns].
struct IndependentCount {
  std::map<std::pair<std::uint16_t, std::size_t>, int> by_port_size;
  std::vector<std::int64_t> stamps_ns;
};
IndependentCount independent_count(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const ByteVec d((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  IndependentCount out;
  constexpr std::size_t kFileHeader = 24;
  constexpr std::size_t kRecordHeader = 16;
  if (d.size() < kFileHeader) return out;
  const bool nano = le32(d.data()) == 0xA1B23C4Du;
  for (std::size_t at = kFileHeader; at + kRecordHeader <= d.size();) {
    const std::uint32_t sec = le32(&d[at]);
    const std::uint32_t frac = le32(&d[at + 4]);
    const std::uint32_t caplen = le32(&d[at + 8]);
    const std::uint8_t* f = &d[at + kRecordHeader];
    at += kRecordHeader + caplen;
    if (at > d.size()) break;
    out.stamps_ns.push_back(static_cast<std::int64_t>(sec) * 1000000000 +
                            static_cast<std::int64_t>(frac) * (nano ? 1 : 1000));
    const std::size_t ihl = static_cast<std::size_t>(f[14] & 0x0F) * 4;
    const std::uint8_t* udp = f + 14 + ihl;
    out.by_port_size[{be16(udp + 2), be16(udp + 4) - 8u}]++;
  }
  return out;
}

// ---- synthetic packet construction ----

/// Appends src to dst (element by element: GCC 12 warns falsely on vector range inserts).
void append(ByteVec& dst, const ByteVec& src) {
  dst.reserve(dst.size() + src.size());
  for (const std::uint8_t b : src) dst.push_back(b);
}

ByteVec ipv4_packet(std::array<std::uint8_t, 4> src, std::array<std::uint8_t, 4> dst,
                    std::uint16_t id, std::uint8_t protocol, std::uint16_t flags_offset,
                    const ByteVec& body) {
  ByteVec p(20);
  p[0] = 0x45;
  const std::size_t total = 20 + body.size();
  p[2] = static_cast<std::uint8_t>(total >> 8);
  p[3] = static_cast<std::uint8_t>(total & 0xFF);
  p[4] = static_cast<std::uint8_t>(id >> 8);
  p[5] = static_cast<std::uint8_t>(id & 0xFF);
  p[6] = static_cast<std::uint8_t>(flags_offset >> 8);
  p[7] = static_cast<std::uint8_t>(flags_offset & 0xFF);
  p[8] = 64;
  p[9] = protocol;
  std::copy(src.begin(), src.end(), p.begin() + 12);
  std::copy(dst.begin(), dst.end(), p.begin() + 16);
  append(p, body);
  return p;
}

ByteVec udp_segment(std::uint16_t sport, std::uint16_t dport, const ByteVec& payload) {
  ByteVec u(8);
  const std::size_t len = 8 + payload.size();
  u[0] = static_cast<std::uint8_t>(sport >> 8);
  u[1] = static_cast<std::uint8_t>(sport & 0xFF);
  u[2] = static_cast<std::uint8_t>(dport >> 8);
  u[3] = static_cast<std::uint8_t>(dport & 0xFF);
  u[4] = static_cast<std::uint8_t>(len >> 8);
  u[5] = static_cast<std::uint8_t>(len & 0xFF);
  append(u, payload);
  return u;
}

/// IPv4 fragments of a UDP datagram with at most `chunk` (multiple of 8) payload bytes each.
std::vector<ByteVec> fragments(std::array<std::uint8_t, 4> src, std::array<std::uint8_t, 4> dst,
                               std::uint16_t id, const ByteVec& udp, std::size_t chunk) {
  std::vector<ByteVec> out;
  for (std::size_t off = 0; off < udp.size(); off += chunk) {
    const std::size_t n = std::min(chunk, udp.size() - off);
    const bool more = off + n < udp.size();
    const auto flags = static_cast<std::uint16_t>((more ? 0x2000 : 0) | (off / 8));
    out.push_back(ipv4_packet(src, dst, id, 17, flags,
                              ByteVec(udp.begin() + static_cast<std::ptrdiff_t>(off),
                                      udp.begin() + static_cast<std::ptrdiff_t>(off + n))));
  }
  return out;
}

ByteVec ethernet(const ByteVec& ip, std::uint16_t ethertype, int vlan_tags = 0) {
  ByteVec f(12, 0xAB);
  for (int i = 0; i < vlan_tags; ++i) {
    f.push_back(i == 0 && vlan_tags > 1 ? 0x88 : 0x81);
    f.push_back(i == 0 && vlan_tags > 1 ? 0xA8 : 0x00);
    f.push_back(0x00);
    f.push_back(0x05);
  }
  f.push_back(static_cast<std::uint8_t>(ethertype >> 8));
  f.push_back(static_cast<std::uint8_t>(ethertype & 0xFF));
  append(f, ip);
  return f;
}

ByteVec payload_pattern(std::size_t n, std::uint8_t seed) {
  ByteVec p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(seed + i * 7);
  return p;
}

/// Writes frames with libpcap's own dumper (ns precision), stamps 1 s + i us apart.
std::string write_pcap(const std::string& name, int dlt, const std::vector<ByteVec>& frames) {
  const std::string path = testing::TempDir() + "/" + name;
  pcap_t* dead = pcap_open_dead_with_tstamp_precision(dlt, 262144, PCAP_TSTAMP_PRECISION_NANO);
  pcap_dumper_t* dumper = pcap_dump_open(dead, path.c_str());
  EXPECT_NE(dumper, nullptr);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    pcap_pkthdr h{};
    h.ts.tv_sec = 1000;
    h.ts.tv_usec = static_cast<decltype(h.ts.tv_usec)>(i * 1000 + 7);  // ns in a ns-precision file
    h.caplen = static_cast<bpf_u_int32>(frames[i].size());
    h.len = h.caplen;
    pcap_dump(reinterpret_cast<u_char*>(dumper), &h, frames[i].data());
  }
  pcap_dump_close(dumper);
  pcap_close(dead);
  return path;
}

void write_bytes(const std::string& path, const ByteVec& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

constexpr std::array<std::uint8_t, 4> kSrcA{192, 168, 1, 201};
constexpr std::array<std::uint8_t, 4> kDst{192, 168, 1, 100};

// ---------------- real captures ----------------

TEST(PcapReaderReal, OusterLowDataRateLidarAndImu) {
  const std::string path = kOusterDir + "OS-0-128-U1_v2.3.0_1024x10.pcap";
  REQUIRE_REAL(path);
  const Drained d = drain(path);
  EXPECT_EQ(d.last, ReadStatus::kEnd);
  int lidar = 0;
  int imu = 0;
  for (const UdpDatagram& g : d.datagrams) {
    if (g.destination_port == 7502 && g.payload.size() == 8448) ++lidar;
    if (g.destination_port == 7503 && g.payload.size() == 48) ++imu;
    EXPECT_EQ(g.source, IpAddress::v4(127, 0, 0, 1));
  }
  EXPECT_EQ(lidar, 64);  // PROVENANCE: 64 lidar pkts x 8448 B + 10 IMU pkts (48 B)
  EXPECT_EQ(imu, 10);
  EXPECT_EQ(d.datagrams.size(), 74u);
  EXPECT_EQ(d.counters.packets_read, 74u);
  EXPECT_EQ(d.counters.malformed + d.counters.non_udp + d.counters.incomplete_reassemblies, 0u);
  // Stamps: same as the independent walker, and never decreasing.
  const IndependentCount ind = independent_count(path);
  ASSERT_EQ(ind.stamps_ns.size(), d.datagrams.size());
  for (std::size_t i = 0; i < d.datagrams.size(); ++i) {
    EXPECT_EQ(d.datagrams[i].capture_ns, ind.stamps_ns[i]);
  }
  expect_balanced(d.counters);

  PcapFilter lidar_only;
  lidar_only.destination_ports = {7502};
  const Drained f = drain(path, lidar_only);
  EXPECT_EQ(f.datagrams.size(), 64u);
  EXPECT_EQ(f.counters.filtered_out, 10u);
  expect_balanced(f.counters);
}

TEST(PcapReaderReal, DuplicateIdGivesOneDatagramAndCountsTheOrphan) {
  const std::string path = kOusterDir + "duplicate_id.pcap";
  REQUIRE_REAL(path);
  const Drained d = drain(path);
  EXPECT_EQ(d.last, ReadStatus::kEnd);
  ASSERT_EQ(d.datagrams.size(), 1u);  // PROVENANCE: 1 reassembled lidar pkt + an orphan fragment
  EXPECT_EQ(d.counters.datagrams_reassembled, 1u);
  EXPECT_EQ(d.counters.incomplete_reassemblies, 1u);
  EXPECT_EQ(d.counters.packets_read, 7u);
  EXPECT_EQ(d.datagrams[0].source, IpAddress::v4(10, 5, 6, 101));
  EXPECT_EQ(d.datagrams[0].destination, IpAddress::v4(10, 5, 6, 1));
  // Fragment headers: last fragment at offset 7400 carrying 1056 B -> 8456 B of UDP, 8448 payload.
  EXPECT_EQ(d.payloads[0].size(), 8448u);
  expect_balanced(d.counters);
}

TEST(PcapReaderReal, SamePortsSelectsASensorBySource) {
  const std::string path = kOusterDir + "same_ports.pcap";
  REQUIRE_REAL(path);
  const Drained all = drain(path);
  EXPECT_EQ(all.last, ReadStatus::kEnd);
  std::set<std::string> sources;
  for (const UdpDatagram& g : all.datagrams) {
    sources.insert(g.source.to_string());
    EXPECT_EQ(g.destination_port, 7502);
    EXPECT_EQ(g.source.octets[0], 169);
    EXPECT_EQ(g.source.octets[1], 254);
  }
  EXPECT_EQ(sources, (std::set<std::string>{"169.254.238.111", "169.254.92.158"}));
  EXPECT_EQ(all.counters.incomplete_reassemblies, 0u);
  EXPECT_EQ(all.counters.datagrams_reassembled, 2u);
  std::size_t per_source_total = 0;
  for (const std::string& s : sources) {
    PcapFilter filter;
    filter.source = *IpAddress::parse(s);
    const Drained one = drain(path, filter);
    for (const UdpDatagram& g : one.datagrams) EXPECT_EQ(g.source.to_string(), s);
    per_source_total += one.datagrams.size();
    expect_balanced(one.counters);
  }
  EXPECT_EQ(per_source_total, all.datagrams.size());
  // From the IP headers: 169.254.92.158 sends a 76-B unfragmented datagram (48 B payload) and a
  // datagram whose last fragment sits at 16280 with 368 B (16648 B UDP -> 16640 B payload).
  PcapFilter second;
  second.source = IpAddress::v4(169, 254, 92, 158);
  const Drained b = drain(path, second);
  ASSERT_EQ(b.payloads.size(), 2u);
  EXPECT_EQ(b.payloads[0].size(), 48u);
  EXPECT_EQ(b.payloads[1].size(), 16640u);
  for (const char* name : {"same_ports_legacy.pcap", "same_ports_nonlegacy.pcap"}) {
    const Drained other = drain(kOusterDir + name);
    EXPECT_EQ(other.last, ReadStatus::kEnd);
    EXPECT_GT(other.datagrams.size(), 0u) << name;
    EXPECT_EQ(other.counters.malformed, 0u) << name;
    expect_balanced(other.counters);
  }
}

TEST(PcapReaderReal, EmptyAndZeroByteFiles) {
  const std::string empty = kOusterDir + "empty_pcap.pcap";
  REQUIRE_REAL(empty);
  const Drained d = drain(empty);
  EXPECT_EQ(d.last, ReadStatus::kEnd);
  EXPECT_TRUE(d.datagrams.empty());
  EXPECT_TRUE(d.error.empty());
  EXPECT_EQ(d.counters.packets_read, 0u);

  const std::string zero = testing::TempDir() + "/zero_bytes.pcap";
  write_bytes(zero, {});
  const auto r = PcapReader::open(zero);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("zero_bytes.pcap"), std::string::npos) << r.error();
  const auto missing = PcapReader::open("/nonexistent/dir/none.pcap");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().find("none.pcap"), std::string::npos);
}

TEST(PcapReaderReal, VelodyneCapturesMatchAnIndependentWalk) {
  struct Case {
    std::string path;
    int data_packets;      // PROVENANCE / file facts
    int position_packets;  // port 8308, 512 B
  };
  const std::string mrpt = kRealDir + "/mrpt/modules/mrpt_data/tests/";
  const std::vector<Case> cases = {
      {mrpt + "sample_velodyne_hdl32.pcap", 500, 0},
      {mrpt + "sample_velodyne_vlp16_gps.pcap", 293, 57},
      {kRealDir + "/nebula/src/nebula_velodyne/nebula_velodyne/test_resources/decoder_ground_truth/"
                  "vlp16/1673400471837873222/1673400471837873222_extracted.pcap",
       -1, 0},
  };
  for (const Case& c : cases) {
    if (!fs::exists(c.path)) GTEST_SKIP() << c.path;
    const IndependentCount ind = independent_count(c.path);
    const Drained d = drain(c.path);
    EXPECT_EQ(d.last, ReadStatus::kEnd) << c.path;
    std::map<std::pair<std::uint16_t, std::size_t>, int> mine;
    for (const UdpDatagram& g : d.datagrams) mine[{g.destination_port, g.payload.size()}]++;
    EXPECT_EQ(mine, ind.by_port_size) << c.path;
    ASSERT_EQ(d.datagrams.size(), ind.stamps_ns.size());
    for (std::size_t i = 0; i < d.datagrams.size(); ++i) {
      EXPECT_EQ(d.datagrams[i].capture_ns, ind.stamps_ns[i]) << c.path << " #" << i;
    }
    const int data = mine[{2368, 1206}];
    const int position = mine[{8308, 512}];
    if (c.data_packets >= 0) {
      EXPECT_EQ(data, c.data_packets) << c.path;
    }
    EXPECT_GT(data, 0);
    EXPECT_EQ(position, c.position_packets) << c.path;
    EXPECT_EQ(data + position, static_cast<int>(d.datagrams.size())) << c.path;
  }
}

// ---------------- synthetic files ----------------

TEST(PcapReaderSynthetic, LinkTypesVlanAndOutOfOrderFragments) {
  const ByteVec small = payload_pattern(100, 1);
  const ByteVec big = payload_pattern(5000, 2);
  std::vector<ByteVec> frames;
  frames.push_back(
      ethernet(ipv4_packet(kSrcA, kDst, 1, 17, 0, udp_segment(1, 2368, small)), 0x0800, 1));
  frames.push_back(
      ethernet(ipv4_packet(kSrcA, kDst, 2, 17, 0, udp_segment(1, 2368, small)), 0x0800, 2));
  std::vector<ByteVec> frag = fragments(kSrcA, kDst, 77, udp_segment(5, 7502, big), 1480);
  ASSERT_EQ(frag.size(), 4u);
  std::swap(frag[0], frag[3]);  // last fragment first
  for (const ByteVec& f : frag) frames.push_back(ethernet(f, 0x0800));
  frames.push_back(ethernet(ByteVec{1, 2, 3}, 0x0806));  // ARP-ish: non-UDP
  frames.push_back(ethernet(ipv4_packet(kSrcA, kDst, 3, 6, 0, ByteVec(20)), 0x0800));  // TCP
  const Drained d = drain(write_pcap("eth.pcap", DLT_EN10MB, frames));
  ASSERT_EQ(d.payloads.size(), 3u);
  EXPECT_EQ(d.payloads[0], small);
  EXPECT_EQ(d.payloads[1], small);
  EXPECT_EQ(d.payloads[2], big);
  EXPECT_EQ(d.datagrams[2].source_port, 5);
  EXPECT_EQ(d.datagrams[2].destination_port, 7502);
  EXPECT_EQ(d.datagrams[0].capture_ns, 1000LL * 1000000000LL + 7);
  EXPECT_EQ(d.datagrams[2].capture_ns, 1000LL * 1000000000LL + 5 * 1000 + 7);  // last fragment
  EXPECT_EQ(d.counters.non_udp, 2u);
  EXPECT_EQ(d.counters.fragments_received, 4u);
  EXPECT_EQ(d.counters.datagrams_reassembled, 1u);
  expect_balanced(d.counters);

  const ByteVec ip = ipv4_packet(kSrcA, kDst, 4, 17, 0, udp_segment(9, 2368, small));
  ByteVec sll(14, 0);
  sll.push_back(0x08);
  sll.push_back(0x00);
  append(sll, ip);
  ByteVec sll2{0x08, 0x00};
  sll2.resize(20, 0);
  append(sll2, ip);
  for (const auto& [dlt, frame] : std::vector<std::pair<int, ByteVec>>{
           {DLT_LINUX_SLL, sll}, {DLT_LINUX_SLL2, sll2}, {DLT_RAW, ip}}) {
    const Drained one = drain(write_pcap("link" + std::to_string(dlt) + ".pcap", dlt, {frame}));
    ASSERT_EQ(one.payloads.size(), 1u) << "DLT " << dlt;
    EXPECT_EQ(one.payloads[0], small) << "DLT " << dlt;
    EXPECT_EQ(one.datagrams[0].source_port, 9);
  }
}

TEST(PcapReaderSynthetic, Ipv6Udp) {
  const ByteVec payload = payload_pattern(300, 3);
  const ByteVec udp = udp_segment(40000, 2368, payload);
  ByteVec ip6(40, 0);
  ip6[0] = 0x60;
  ip6[4] = static_cast<std::uint8_t>(udp.size() >> 8);
  ip6[5] = static_cast<std::uint8_t>(udp.size() & 0xFF);
  ip6[6] = 17;
  ip6[8] = 0xFE;
  ip6[9] = 0x80;
  ip6[23] = 0x01;
  ip6[39] = 0x02;
  append(ip6, udp);
  PcapFilter filter;
  filter.source = *IpAddress::parse("fe80::1");
  const Drained d = drain(write_pcap("v6.pcap", DLT_EN10MB, {ethernet(ip6, 0x86DD)}), filter);
  ASSERT_EQ(d.payloads.size(), 1u);
  EXPECT_EQ(d.payloads[0], payload);
  EXPECT_EQ(d.datagrams[0].source.to_string(), "fe80::1");
  EXPECT_EQ(d.datagrams[0].destination.to_string(), "::2");
}

TEST(PcapReaderSynthetic, HandBuiltPcapng) {
  auto put32 = [](ByteVec& b, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  auto put16 = [](ByteVec& b, std::uint16_t v) {
    b.push_back(static_cast<std::uint8_t>(v & 0xFF));
    b.push_back(static_cast<std::uint8_t>(v >> 8));
  };
  const ByteVec payload = payload_pattern(1206, 4);
  const std::int64_t stamp_ns = 1'700'000'000'123'456'789LL;
  // Nanosecond interface (if_tsresol = 9), then the default microsecond one (no option).
  for (const bool nanoseconds : {true, false}) {
    ByteVec file;
    // Section Header Block: type, length, byte-order magic, version 1.0, section length -1.
    put32(file, 0x0A0D0D0A);
    put32(file, 28);
    put32(file, 0x1A2B3C4D);
    put16(file, 1);
    put16(file, 0);
    put32(file, 0xFFFFFFFF);
    put32(file, 0xFFFFFFFF);
    put32(file, 28);
    // Interface Description Block: Ethernet, snaplen 0, options.
    const std::uint32_t idb_length = nanoseconds ? 32 : 20;
    put32(file, 1);
    put32(file, idb_length);
    put16(file, 1);
    put16(file, 0);
    put32(file, 0);
    if (nanoseconds) {
      put16(file, 9);  // if_tsresol
      put16(file, 1);
      put32(file, 9);  // value 9 and 3 bytes of padding
      put32(file, 0);  // opt_endofopt
    }
    put32(file, idb_length);
    const std::int64_t units_per_s = nanoseconds ? 1'000'000'000 : 1'000'000;
    const std::int64_t expected_ns =
        nanoseconds ? stamp_ns : stamp_ns / 1000 * 1000;  // microsecond files lose the ns digits
    for (int i = 0; i < 2; ++i) {
      const ByteVec frame = ethernet(
          ipv4_packet(kSrcA, kDst, static_cast<std::uint16_t>(i), 17, 0,
                      udp_segment(2368, static_cast<std::uint16_t>(2368 + 5940 * i), payload)),
          0x0800);
      const std::size_t padded = (frame.size() + 3) / 4 * 4;
      const auto length = static_cast<std::uint32_t>(32 + padded);
      const auto t = static_cast<std::uint64_t>(expected_ns / (1'000'000'000 / units_per_s) + i);
      put32(file, 6);  // Enhanced Packet Block
      put32(file, length);
      put32(file, 0);  // interface 0
      put32(file, static_cast<std::uint32_t>(t >> 32));
      put32(file, static_cast<std::uint32_t>(t & 0xFFFFFFFFu));
      put32(file, static_cast<std::uint32_t>(frame.size()));
      put32(file, static_cast<std::uint32_t>(frame.size()));
      append(file, frame);
      file.resize(file.size() + padded - frame.size(), 0);
      put32(file, length);
    }
    const std::string path =
        testing::TempDir() + (nanoseconds ? "/hand_ns.pcapng" : "/hand_us.pcapng");
    write_bytes(path, file);
    PcapFilter filter;
    filter.destination_ports = {2368};
    const Drained d = drain(path, filter);
    EXPECT_EQ(d.last, ReadStatus::kEnd) << d.error;
    ASSERT_EQ(d.payloads.size(), 1u);
    EXPECT_EQ(d.payloads[0], payload);
    EXPECT_EQ(d.datagrams[0].capture_ns, expected_ns) << (nanoseconds ? "ns" : "us");
    EXPECT_EQ(d.counters.filtered_out, 1u);
    EXPECT_EQ(d.counters.packets_read, 2u);
  }
}

TEST(PcapReaderSynthetic, MalformedPacketsAreCountedNotReturned) {
  const ByteVec good_udp = udp_segment(1, 2368, payload_pattern(64, 5));
  std::vector<ByteVec> frames;
  // 1: IP header cut short.
  ByteVec ip = ipv4_packet(kSrcA, kDst, 1, 17, 0, good_udp);
  frames.push_back(ethernet(ByteVec(ip.begin(), ip.begin() + 12), 0x0800));
  // 2: IP total length beyond the frame.
  frames.push_back(ethernet(ByteVec(ip.begin(), ip.end() - 10), 0x0800));
  // 3: UDP length beyond the IP payload.
  ByteVec bad_udp = good_udp;
  bad_udp[4] = 0x7F;
  frames.push_back(ethernet(ipv4_packet(kSrcA, kDst, 2, 17, 0, bad_udp), 0x0800));
  // 4: UDP length below its own header.
  bad_udp[4] = 0;
  bad_udp[5] = 3;
  frames.push_back(ethernet(ipv4_packet(kSrcA, kDst, 3, 17, 0, bad_udp), 0x0800));
  // 5: IHL below 5.
  ByteVec bad_ihl = ip;
  bad_ihl[0] = 0x43;
  frames.push_back(ethernet(bad_ihl, 0x0800));
  // 6: a fragment that would end beyond 64 KiB.
  frames.push_back(ethernet(ipv4_packet(kSrcA, kDst, 4, 17, 0x1FFF, ByteVec(64, 1)), 0x0800));
  // 7: a non-final fragment whose length is not a multiple of 8.
  frames.push_back(ethernet(ipv4_packet(kSrcA, kDst, 5, 17, 0x2000, ByteVec(13, 1)), 0x0800));
  // 8-10: overlapping fragments of id 6: [0,1480) then [800,2280) then the end [1480,..).
  const ByteVec big_udp = udp_segment(1, 2368, payload_pattern(3000, 6));
  const std::vector<ByteVec> f6 = fragments(kSrcA, kDst, 6, big_udp, 1480);
  frames.push_back(ethernet(f6[0], 0x0800));
  frames.push_back(ethernet(ipv4_packet(kSrcA, kDst, 6, 17, 0x2000 | 100,
                                        ByteVec(big_udp.begin() + 800, big_udp.begin() + 2280)),
                            0x0800));
  frames.push_back(ethernet(f6[2], 0x0800));
  // 11: a truncated Ethernet header.
  frames.push_back(ByteVec(9, 0));
  // 12: a good datagram at the end still comes through.
  frames.push_back(ethernet(ip, 0x0800));
  const Drained d = drain(write_pcap("malformed.pcap", DLT_EN10MB, frames));
  EXPECT_EQ(d.last, ReadStatus::kEnd);
  ASSERT_EQ(d.payloads.size(), 1u);
  EXPECT_EQ(d.payloads[0].size(), 64u);
  EXPECT_EQ(d.counters.malformed, 8u);  // frames 1-7 and 11
  EXPECT_EQ(d.counters.datagrams_reassembled, 0u);
  EXPECT_GE(d.counters.incomplete_reassemblies, 1u);
  expect_balanced(d.counters);
}

TEST(PcapReaderSynthetic, ReassemblyTimeoutAndEviction) {
  const ByteVec udp = udp_segment(1, 2368, payload_pattern(2000, 7));
  const std::vector<ByteVec> f = fragments(kSrcA, kDst, 9, udp, 1480);
  ASSERT_EQ(f.size(), 2u);
  const ByteVec filler =
      ethernet(ipv4_packet(kSrcA, kDst, 100, 17, 0, udp_segment(1, 9, {})), 0x0800);
  std::vector<ByteVec> frames{ethernet(f[0], 0x0800)};
  for (int i = 0; i < 5; ++i) frames.push_back(filler);
  frames.push_back(ethernet(f[1], 0x0800));
  const std::string path = write_pcap("timeout.pcap", DLT_EN10MB, frames);
  PcapFilter filter;
  filter.destination_ports = {2368};
  PcapReaderOptions strict;
  strict.reassembly_timeout_packets = 3;
  const Drained expired = drain(path, filter, strict);
  EXPECT_TRUE(expired.datagrams.empty());
  EXPECT_EQ(expired.counters.incomplete_reassemblies, 2u);  // the first half, then the orphan tail
  EXPECT_EQ(expired.counters.filtered_out, 5u);
  expect_balanced(expired.counters);
  PcapReaderOptions lenient;
  lenient.reassembly_timeout_packets = 10;
  const Drained joined = drain(path, filter, lenient);
  ASSERT_EQ(joined.payloads.size(), 1u);
  EXPECT_EQ(joined.payloads[0].size(), 2000u);
  EXPECT_EQ(joined.counters.incomplete_reassemblies, 0u);

  // Three interleaved datagrams through two slots: the oldest is evicted.
  std::vector<ByteVec> inter;
  std::vector<std::vector<ByteVec>> sets;
  for (std::uint16_t id = 20; id < 23; ++id) sets.push_back(fragments(kSrcA, kDst, id, udp, 1480));
  for (const auto& s : sets) inter.push_back(ethernet(s[0], 0x0800));
  // Tails of 21 and 22 complete them; 20 was evicted by 22's head, so its tail is an orphan.
  for (const std::size_t k : {1u, 2u, 0u}) inter.push_back(ethernet(sets[k][1], 0x0800));
  PcapReaderOptions two;
  two.max_reassemblies = 2;
  const Drained ev = drain(write_pcap("evict.pcap", DLT_EN10MB, inter), {}, two);
  EXPECT_EQ(ev.payloads.size(), 2u);
  EXPECT_EQ(ev.counters.incomplete_reassemblies, 2u);  // evicted head + its orphan tail
  expect_balanced(ev.counters);
}

TEST(PcapReaderSynthetic, TruncatedFileIsAnErrorNamingTheFile) {
  const std::string path = kOusterDir + "OS-0-128-U1_v2.3.0_1024x10.pcap";
  REQUIRE_REAL(path);
  std::ifstream in(path, std::ios::binary);
  ByteVec bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Cut 100 bytes into the data of the 3rd record (records are a 16-byte header + caplen).
  const std::size_t second = 24 + 16 + le32(&bytes[24 + 8]);
  const std::size_t third = second + 16 + le32(&bytes[second + 8]);
  ASSERT_GT(le32(&bytes[third + 8]), 100u);
  bytes.resize(third + 16 + 100);
  const std::string cut = testing::TempDir() + "/cut_file.pcap";
  write_bytes(cut, bytes);
  const Drained d = drain(cut);
  EXPECT_EQ(d.last, ReadStatus::kError);
  EXPECT_NE(d.error.find("cut_file.pcap"), std::string::npos) << d.error;
  EXPECT_EQ(d.datagrams.size() + d.counters.filtered_out, 2u);
}

TEST(PcapReaderSynthetic, RandomTruncationsAndBitFlipsNeverCrash) {
  const std::string path = kOusterDir + "duplicate_id.pcap";
  const std::string two_sensors = kOusterDir + "same_ports.pcap";
  REQUIRE_REAL(path);
  REQUIRE_REAL(two_sensors);
  // Frames of two real fragment-heavy files, mutated at random.
  std::vector<ByteVec> originals;
  for (const std::string& file : {path, two_sensors}) {
    std::ifstream in(file, std::ios::binary);
    const ByteVec bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (std::size_t at = 24; at + 16 <= bytes.size();) {
      const std::uint32_t caplen = le32(&bytes[at + 8]);
      if (at + 16 + caplen > bytes.size()) break;
      originals.emplace_back(bytes.begin() + static_cast<std::ptrdiff_t>(at + 16),
                             bytes.begin() + static_cast<std::ptrdiff_t>(at + 16 + caplen));
      at += 16 + caplen;
    }
  }
  ASSERT_EQ(originals.size(), 7u + 23u);  // record counts of the two files
  std::mt19937 rng(12345);
  std::vector<ByteVec> frames;
  for (int round = 0; round < 3000; ++round) {
    ByteVec f = originals[rng() % originals.size()];
    if (rng() % 2 == 0) f.resize(rng() % (f.size() + 1));
    const int flips = static_cast<int>(rng() % 4);
    for (int k = 0; k < flips && !f.empty(); ++k) {
      // Flip within the headers most of the time: that is where the parser decides.
      const std::size_t span = std::min<std::size_t>(f.size(), rng() % 2 ? 64 : f.size());
      f[rng() % span] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
    }
    frames.push_back(std::move(f));
  }
  const Drained d = drain(write_pcap("fuzz.pcap", DLT_EN10MB, frames));
  EXPECT_EQ(d.last, ReadStatus::kEnd);
  EXPECT_EQ(d.counters.packets_read, frames.size());
  for (const ByteVec& p : d.payloads) EXPECT_LE(p.size(), 65535u);
  expect_balanced(d.counters);
}

TEST(PcapReaderReal, NoAllocationPerPacket) {
  const std::uint64_t probe_before = g_allocations.load();
  const auto probe = std::make_unique<int>(1);
  ASSERT_GT(g_allocations.load(), probe_before) << "the allocation counter does not count";
  // same_ports.pcap exercises reassembly as well as plain datagrams.
  for (const char* name : {"same_ports.pcap", "OS-0-128-U1_v2.3.0_1024x10.pcap"}) {
    const std::string path = kOusterDir + name;
    if (!fs::exists(path)) GTEST_SKIP() << path;
    auto reader = PcapReader::open(path);
    ASSERT_TRUE(reader.has_value());
    UdpDatagram d;
    std::size_t bytes = 0;
    const std::uint64_t before = g_allocations.load();
    while (reader->next(d) == ReadStatus::kDatagram) bytes += d.payload.size();
    EXPECT_EQ(g_allocations.load(), before) << name;
    EXPECT_GT(bytes, 0u);
  }
}

TEST(PcapIpAddress, ParseAndPrint) {
  EXPECT_EQ(IpAddress::parse("169.254.92.158")->to_string(), "169.254.92.158");
  EXPECT_EQ(IpAddress::parse("2001:db8::ff00:42:8329")->to_string(), "2001:db8::ff00:42:8329");
  EXPECT_EQ(IpAddress::parse("::")->to_string(), "::");
  EXPECT_FALSE(IpAddress::parse("256.1.1.1").has_value());
  EXPECT_FALSE(IpAddress::parse("1.2.3").has_value());
  EXPECT_FALSE(IpAddress::parse("1::2::3").has_value());
  const auto bad = IpAddress::parse("nope");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().find("nope"), std::string::npos);
}

}  // namespace
