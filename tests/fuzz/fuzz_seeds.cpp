/// @file fuzz_seeds.cpp
/// Seed-corpus builder for the fuzz targets (run by tools/fuzz; writes only into the build
/// directory, never into the repository):
///   fuzz_seeds records PCAP OUT_DIR PREFIX GROUP MAX_FILES [PORT...]
///       UDP payloads of PCAP (optionally only these destination ports), GROUP consecutive ones
///       per file in the targets' record framing ([u16 LE length][bytes]), at most MAX_FILES
///   fuzz_seeds raw PCAP OUT_DIR PREFIX MAX_FILES [PORT...]
///       one payload per file, as is
///   fuzz_seeds pcap-head PCAP OUT_FILE RECORDS
///       a classic pcap file cut after its first RECORDS records
///   fuzz_seeds livox OUT_DIR
///       simulated Mid-360 point (cartesian high / low) and IMU packets from liod's encoder
///   fuzz_seeds mcap OUT_DIR
///       small MCAP files from liod's writer: two topics, 1 KiB chunks, no / zstd / lz4
///       compression, times out of order (chunks overlapping), and one with no messages
/// Exit status 0 on success, 1 with a message on stderr.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "liod/bag/bag_writer.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/livox/livox.hpp"

namespace {

namespace io = liod::drivers::io;
namespace livox = liod::drivers::livox;

int fail(const std::string& message) {
  std::fprintf(stderr, "fuzz_seeds: %s\n", message.c_str());
  return 1;
}

bool write_file(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

void append_record(std::vector<std::uint8_t>& file, liod::drivers::Bytes payload) {
  const std::size_t n = payload.size() > 0xFFFF ? 0xFFFF : payload.size();
  file.push_back(static_cast<std::uint8_t>(n & 0xFFU));
  file.push_back(static_cast<std::uint8_t>(n >> 8U));
  file.insert(file.end(), payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(n));
}

/// records / raw: GROUP datagrams per file (raw: 1, unframed).
int from_pcap(bool framed, int argc, char** argv) {
  const int fixed = framed ? 7 : 6;
  if (argc < fixed) return fail("records/raw: missing arguments");
  const std::string pcap = argv[2];
  const std::string dir = argv[3];
  const std::string prefix = argv[4];
  const int group = framed ? std::atoi(argv[5]) : 1;
  const int max_files = std::atoi(argv[framed ? 6 : 5]);
  io::PcapFilter filter;
  for (int i = fixed; i < argc; ++i) {
    filter.destination_ports.push_back(static_cast<std::uint16_t>(std::atoi(argv[i])));
  }
  auto reader = io::PcapReader::open(pcap, filter);
  if (!reader) return fail(reader.error());
  io::UdpDatagram datagram;
  std::vector<std::uint8_t> file;
  int in_file = 0;
  int files = 0;
  const auto flush = [&]() -> bool {
    if (in_file == 0) return true;
    const std::string path = dir + "/" + prefix + "_" + std::to_string(files++);
    in_file = 0;
    const bool ok = write_file(path, file);
    file.clear();
    return ok;
  };
  while (files < max_files && reader->next(datagram) == io::ReadStatus::kDatagram) {
    if (framed) {
      append_record(file, datagram.payload);
    } else {
      file.assign(datagram.payload.begin(), datagram.payload.end());
    }
    if (++in_file >= group && !flush()) return fail("cannot write into " + dir);
  }
  if (files < max_files && !flush()) return fail("cannot write into " + dir);
  if (!reader->error().empty()) return fail(reader->error());
  if (files == 0) return fail(pcap + ": no datagram for the seed corpus");
  return 0;
}

std::uint32_t u32_at(const std::vector<std::uint8_t>& b, std::size_t o, bool swap) {
  std::uint32_t v = std::uint32_t{b[o]} | (std::uint32_t{b[o + 1]} << 8U) |
                    (std::uint32_t{b[o + 2]} << 16U) | (std::uint32_t{b[o + 3]} << 24U);
  if (swap) v = __builtin_bswap32(v);
  return v;
}

int pcap_head(int argc, char** argv) {
  if (argc != 5) return fail("pcap-head: PCAP OUT_FILE RECORDS");
  std::ifstream in(argv[2], std::ios::binary);
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in),
                                        std::istreambuf_iterator<char>()};
  constexpr std::size_t kGlobalHeader = 24;
  constexpr std::size_t kRecordHeader = 16;
  if (bytes.size() < kGlobalHeader) return fail(std::string(argv[2]) + ": not a pcap file");
  const std::uint32_t magic = u32_at(bytes, 0, false);
  const bool swap = magic == 0xD4C3B2A1U || magic == 0x4D3CB2A1U;
  if (!swap && magic != 0xA1B2C3D4U && magic != 0xA1B23C4DU) {
    return fail(std::string(argv[2]) + ": not a classic pcap file");
  }
  std::size_t end = kGlobalHeader;
  for (int i = 0; i < std::atoi(argv[4]) && end + kRecordHeader <= bytes.size(); ++i) {
    const std::size_t next = end + kRecordHeader + u32_at(bytes, end + 8, swap);
    if (next > bytes.size()) break;
    end = next;
  }
  const std::vector<std::uint8_t> head(bytes.begin(),
                                       bytes.begin() + static_cast<std::ptrdiff_t>(end));
  if (!write_file(argv[3], head)) return fail(std::string("cannot write ") + argv[3]);
  return 0;
}

/// Simulated Mid-360 traffic: a ring of points at 10 m, 5 us apart, as the encoder packs them.
int livox_seeds(int argc, char** argv) {
  if (argc != 3) return fail("livox: OUT_DIR");
  const std::string dir = argv[2];
  constexpr liod::StampNs kStartNs = 1'700'000'000'000'000'000;
  struct Spec {
    const char* name;
    livox::DataType type;
    int points;
  };
  for (const Spec& spec : {Spec{"livox_high_3", livox::DataType::kCartesianHigh, 288},
                           Spec{"livox_low_3", livox::DataType::kCartesianLow, 288},
                           Spec{"livox_high_window", livox::DataType::kCartesianHigh, 4800}}) {
    std::vector<std::uint8_t> file;
    livox::PointEncoderConfig config;
    config.data_type = spec.type;
    auto encoder = livox::PointEncoder::create(
        config,
        [&file](liod::drivers::Bytes packet, liod::StampNs) { append_record(file, packet); });
    if (!encoder) return fail(encoder.error());
    for (int i = 0; i < spec.points; ++i) {
      const double a = 2.0 * M_PI * i / 1000.0;
      liod::LidarPoint p;
      p.x = static_cast<float>(10.0 * std::cos(a));
      p.y = static_cast<float>(10.0 * std::sin(a));
      p.z = static_cast<float>((i % 4) * 0.5 - 1.0);
      p.intensity = static_cast<float>(i % 256);
      encoder->push(p, kStartNs + i * livox::kMid360PointPeriodNs,
                    static_cast<std::uint8_t>(i % 3 == 0 ? 0x10 : 0x00));
    }
    encoder->flush();
    if (!write_file(dir + "/" + spec.name, file)) return fail("cannot write into " + dir);
  }
  std::vector<std::uint8_t> file;
  std::vector<std::uint8_t> packet(64);
  for (int i = 0; i < 5; ++i) {
    liod::ImuSample s;
    s.stamp_ns = kStartNs + i * 5'000'000;
    s.gyro_radps = {0.01 * i, -0.02, 0.03};
    s.accel_mps2 = {0.1, 0.2, 9.81};
    const std::size_t n =
        livox::encode_imu_packet(s, static_cast<std::uint16_t>(i), livox::TimeType::kPtp, packet);
    if (n == 0) return fail("livox IMU encoder failed");
    append_record(file, {packet.data(), n});
  }
  if (!write_file(dir + "/livox_imu_5", file)) return fail("cannot write into " + dir);
  return 0;
}

int mcap_seeds(int argc, char** argv) {
  if (argc != 3) return fail("usage: fuzz_seeds mcap OUT_DIR");
  const std::string dir = argv[2];
  const struct {
    liod::bag::McapCompression compression;
    const char* name;
    int messages;
  } kinds[] = {{liod::bag::McapCompression::kNone, "none", 24},
               {liod::bag::McapCompression::kZstd, "zstd", 24},
               {liod::bag::McapCompression::kLz4, "lz4", 24},
               {liod::bag::McapCompression::kNone, "empty", 0}};
  for (const auto& k : kinds) {
    liod::bag::BagWriterOptions o;
    o.compression = k.compression;
    o.chunk_size = 1024;
    const std::string path = dir + "/mcap_" + k.name + ".mcap";
    auto w = liod::bag::BagWriter::create(path, o);
    if (!w) return fail(w.error());
    if (!(*w)->add_topic("/a", "pkg/msg/A", liod::bag::Encoding::kCdr, "uint8[] data\n") ||
        !(*w)->add_topic("/b", "pkg/B", liod::bag::Encoding::kRos1, "uint8[] data\n")) {
      return fail("mcap: add_topic failed");
    }
    for (int i = 0; i < k.messages; ++i) {
      const std::vector<std::uint8_t> data(static_cast<std::size_t>(20 + 7 * i),
                                           static_cast<std::uint8_t>(i));
      const std::int64_t t = 1000 + 10 * i + (i % 3 == 0 ? 25 : 0);
      if (!(*w)->write(static_cast<std::size_t>(i % 2), t, data)) return fail("mcap: write");
    }
    if (auto r = (*w)->close(); !r) return fail(r.error());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string command = argc > 1 ? argv[1] : "";
  if (command == "records") return from_pcap(true, argc, argv);
  if (command == "raw") return from_pcap(false, argc, argv);
  if (command == "pcap-head") return pcap_head(argc, argv);
  if (command == "livox") return livox_seeds(argc, argv);
  if (command == "mcap") return mcap_seeds(argc, argv);
  return fail("usage: fuzz_seeds records|raw|pcap-head|livox|mcap ... (see fuzz_seeds.cpp)");
}
