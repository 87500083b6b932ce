// The Ouster SDK's own expectations on its real captures: tests/pcaps/*_digest.json hold md5s of
// every decoded field, computed by the SDK's python/src/ouster/sdk/core/_digest.py and checked by
// its test_scans_digest for the five datasets legacy-2.0, legacy-2.1, dual-2.2, single-2.3 and
// low-data-rate-2.3. What the SDK hashes (facts from _digest.py and parsing.cpp):
//  * "packet_hash": one md5 per key over all lidar packets in capture order (IMU packets are
//    excluded). Column headers are per-column arrays of the packet: TIMESTAMP u64, ENCODER_COUNT
//    u32 (LEGACY column header bytes 12-15, else 0), MEASUREMENT_ID u16, STATUS u32 (LEGACY: the
//    32-bit column footer; else the 16-bit status word), FRAME_ID u16 (LEGACY column frame id,
//    else 0). Channel fields are pixels_per_column x columns_per_packet images, row-major (row =
//    beam), in the SDK's field dtype: RANGE/RANGE2 u32 [mm], SIGNAL/SIGNAL2/NEAR_IR u16,
//    REFLECTIVITY/REFLECTIVITY2/FLAGS/FLAGS2 u8, RAW32_WORDn u32 (the n-th LE word of the pixel).
//  * "scans": one entry per frame the SDK's batcher yields (each capture holds exactly one frame):
//    FRAME_ID as a decimal string; TIMESTAMP, STATUS and ENCODER_COUNT as u64[W], MEASUREMENT_ID
//    as u16[W], indexed by measurement id; each default field as a staggered (not destaggered)
//    H x W row-major image in its dtype, column = measurement id. The SDK's check() skips
//    ENCODER_COUNT; it is compared here anyway.
// All arrays are little-endian (numpy's native x86 layout, `ndarray.tobytes()`).

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "unit/drivers/ouster/md5.hpp"

namespace {

using namespace liod::drivers::ouster;  // NOLINT: test file
using liod::drivers::Bytes;
using liod::test::Md5;

const std::string kPcapDir = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/";

std::string md5_hex(std::string_view s) {
  Md5 m;
  m.update(
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()));
  return m.hex_digest();
}

TEST(Md5, Rfc1321TestSuite) {
  // RFC 1321 appendix A.5.
  EXPECT_EQ(md5_hex(""), "d41d8cd98f00b204e9800998ecf8427e");
  EXPECT_EQ(md5_hex("a"), "0cc175b9c0f1b6a831c399e269772661");
  EXPECT_EQ(md5_hex("abc"), "900150983cd24fb0d6963f7d28e17f72");
  EXPECT_EQ(md5_hex("message digest"), "f96b697d7cb7938d525a2f31aaf161d0");
  EXPECT_EQ(md5_hex("abcdefghijklmnopqrstuvwxyz"), "c3fcd3d76192e4007dfb496cca67e13b");
  EXPECT_EQ(md5_hex("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789"),
            "d174ab98d277d9f5a5611c2c9f419d9f");
  EXPECT_EQ(md5_hex("1234567890123456789012345678901234567890123456789012345678901234567890123456"
                    "7890"),
            "57edf4a22be3c955ac49da2e2107b67a");
}

TEST(Md5, ChunkedUpdatesEqualOneShotAcrossBlockBoundaries) {
  std::vector<std::uint8_t> data(300);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 7 + 3);
  for (const std::size_t n : {55U, 56U, 63U, 64U, 65U, 119U, 128U, 300U}) {
    Md5 whole;
    whole.update(std::span<const std::uint8_t>(data.data(), n));
    Md5 parts;
    for (std::size_t i = 0; i < n; i += 13) {
      parts.update(
          std::span<const std::uint8_t>(data.data() + i, std::min<std::size_t>(13, n - i)));
    }
    EXPECT_EQ(parts.hex_digest(), whole.hex_digest()) << n;
  }
  Md5 le;
  le.update_le(0x34333231U, 4);  // "1234"
  EXPECT_EQ(le.hex_digest(), md5_hex("1234"));
}

/// One channel field the SDK hashes: its key, dtype size and where liod decodes it.
struct FieldSpec {
  std::string_view key;
  int bytes;
  std::uint64_t (*value)(const LidarPacket&, std::size_t);
  int (*width)(const ProfileLayout&);  ///< 0 = absent in the profile
};

constexpr std::array<FieldSpec, 9> kFields{{
    {"RANGE", 4, [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.range_mm[i]; },
     [](const ProfileLayout& l) { return l.range.width; }},
    {"RANGE2", 4,
     [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.range2_mm[i]; },
     [](const ProfileLayout& l) { return l.range2.width; }},
    {"SIGNAL", 2, [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.signal[i]; },
     [](const ProfileLayout& l) { return l.signal.width; }},
    {"SIGNAL2", 2,
     [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.signal2[i]; },
     [](const ProfileLayout& l) { return l.signal2.width; }},
    {"REFLECTIVITY", 1,
     [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.reflectivity[i]; },
     [](const ProfileLayout& l) { return l.reflectivity.width; }},
    {"REFLECTIVITY2", 1,
     [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.reflectivity2[i]; },
     [](const ProfileLayout& l) { return l.reflectivity2.width; }},
    {"NEAR_IR", 2,
     [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.near_ir[i]; },
     [](const ProfileLayout& l) { return l.near_ir.width; }},
    {"FLAGS", 1, [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.flags[i]; },
     [](const ProfileLayout& l) { return l.flags.width; }},
    {"FLAGS2", 1, [](const LidarPacket& p, std::size_t i) -> std::uint64_t { return p.flags2[i]; },
     [](const ProfileLayout& l) { return l.flags2.width; }},
}};

constexpr int kRawWordBytes = 4;
constexpr int kMaxRawWords = 4;
constexpr std::string_view kRawWordPrefix = "RAW32_WORD";

/// Start of pixel (column c, row r) of a packet, from the codec's layout tables.
std::size_t pixel_offset(const LidarPacketCodec& codec, int c, int r) {
  const PacketSizes& s = codec.sizes();
  return static_cast<std::size_t>(s.header + c * s.column + s.column_header +
                                  r * codec.layout().bytes_per_pixel);
}

using Digest = std::map<std::string, std::string>;

/// Field dtypes that changed between SDK versions. The current SDK (tests/pcaps digests) hashes
/// each field in its own dtype; the 2021 SDK (ouster_example python 0.2, the os-992011000121
/// digest) hashed LEGACY REFLECTIVITY packet images as u16 and every scan field image as u32.
struct SdkEra {
  int packet_reflectivity_bytes = 1;
  int scan_field_bytes = 0;  ///< 0 = the field's own dtype
};
constexpr SdkEra kCurrentSdk{};
constexpr SdkEra kSdk2021{.packet_reflectivity_bytes = 2, .scan_field_bytes = 4};

/// Per-key hashes of one frame, assembled from decoded packets by measurement id.
class FrameImages {
 public:
  FrameImages(const LidarPacketCodec& codec, int columns_per_frame)
      : rows_(codec.pixels_per_column()), width_(columns_per_frame) {
    const auto w = static_cast<std::size_t>(width_);
    timestamp_.assign(w, 0);
    status_.assign(w, 0);
    measurement_id_.assign(w, 0);
    encoder_.assign(w, 0);
    for (const FieldSpec& f : kFields) {
      if (f.width(codec.layout()) > 0) {
        images_[std::string(f.key)].assign(w * static_cast<std::size_t>(rows_), 0);
      }
    }
  }

  /// Places the packet's columns; false when a measurement id is outside the frame.
  bool add(const LidarPacket& p) {
    frame_id_ = p.frame_id;
    for (std::size_t c = 0; c < p.columns.size(); ++c) {
      const ColumnHeader& h = p.columns[c];
      if (h.measurement_id >= width_) return false;
      const std::size_t m = h.measurement_id;
      timestamp_[m] = h.timestamp_ns;
      status_[m] = h.status;
      measurement_id_[m] = h.measurement_id;
      encoder_[m] = h.encoder_count;
      for (const FieldSpec& f : kFields) {
        auto it = images_.find(std::string(f.key));
        if (it == images_.end()) continue;
        for (int r = 0; r < rows_; ++r) {
          const std::size_t src = c * static_cast<std::size_t>(rows_) + static_cast<std::size_t>(r);
          it->second[static_cast<std::size_t>(r * width_) + m] = f.value(p, src);
        }
      }
    }
    return true;
  }

  [[nodiscard]] std::uint32_t frame_id() const { return frame_id_; }

  [[nodiscard]] Digest digest(const SdkEra& era) const {
    Digest d;
    d["FRAME_ID"] = std::to_string(frame_id_);
    d["TIMESTAMP"] = hash(timestamp_, 8);
    d["STATUS"] = hash(status_, 8);
    d["MEASUREMENT_ID"] = hash(measurement_id_, 2);
    d["ENCODER_COUNT"] = hash(encoder_, 8);
    for (const FieldSpec& f : kFields) {
      auto it = images_.find(std::string(f.key));
      if (it != images_.end()) {
        d[std::string(f.key)] =
            hash(it->second, era.scan_field_bytes > 0 ? era.scan_field_bytes : f.bytes);
      }
    }
    return d;
  }

 private:
  static std::string hash(const std::vector<std::uint64_t>& v, int bytes) {
    Md5 m;
    for (const std::uint64_t x : v) m.update_le(x, bytes);
    return m.hex_digest();
  }

  int rows_;
  int width_;
  std::uint32_t frame_id_ = 0;
  std::vector<std::uint64_t> timestamp_, status_, measurement_id_, encoder_;
  std::map<std::string, std::vector<std::uint64_t>> images_;
};

struct Computed {
  int lidar_packets = 0;
  int valid_columns = 0;
  Digest packet_hash;
  std::vector<Digest> frames;
  std::vector<Sweep> sweeps;            ///< FrameAssembler's view of the same packets
  std::string legacy_u16_reflectivity;  ///< LEGACY only: md5 of bytes 4-5 read as u16
};

/// Every lidar packet of `base`.pcap (destination port of the metadata) in capture order.
std::vector<std::vector<std::uint8_t>> pcap_packets(const std::string& base, const Metadata& meta) {
  std::vector<std::vector<std::uint8_t>> out;
  liod::drivers::io::PcapFilter filter;
  filter.destination_ports = {static_cast<std::uint16_t>(meta.udp_port_lidar)};
  auto reader = liod::drivers::io::PcapReader::open(kPcapDir + base + ".pcap", filter);
  EXPECT_TRUE(reader.has_value()) << (reader ? "" : reader.error());
  if (!reader) return out;
  liod::drivers::io::UdpDatagram d;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    out.emplace_back(d.payload.begin(), d.payload.end());
  }
  return out;
}

/// Decodes every packet of lidar-packet size with liod's codec and hashes it the way the SDK does.
std::optional<Computed> compute(const Metadata& meta,
                                const std::vector<std::vector<std::uint8_t>>& packets,
                                const SdkEra& era) {
  auto codec = LidarPacketCodec::create(meta);
  EXPECT_TRUE(codec.has_value()) << (codec ? "" : codec.error());
  auto assembler = FrameAssembler::create(meta);
  EXPECT_TRUE(assembler.has_value()) << (assembler ? "" : assembler.error());
  if (!codec || !assembler) return std::nullopt;

  const int rows = codec->pixels_per_column();
  const int cols = codec->columns_per_packet();
  const bool legacy = codec->layout().legacy;
  const int raw_words = std::min(kMaxRawWords, codec->layout().bytes_per_pixel / kRawWordBytes);
  std::map<std::string, Md5> packet;
  Md5 legacy_refl16;
  Computed out;
  std::optional<FrameImages> frame;
  LidarPacket p = codec->make_packet();
  Sweep sweep;
  for (const std::vector<std::uint8_t>& bytes : packets) {
    const Bytes data(bytes);
    if (data.size() != static_cast<std::size_t>(codec->sizes().packet)) continue;
    const PacketStatus st = codec->decode(data, p);
    EXPECT_EQ(st, PacketStatus::kOk) << to_string(st);
    if (st != PacketStatus::kOk) continue;
    ++out.lidar_packets;
    if (assembler->add_packet(data, sweep)) out.sweeps.push_back(sweep);
    for (const ColumnHeader& h : p.columns) {
      packet["TIMESTAMP"].update_le(h.timestamp_ns, 8);
      packet["ENCODER_COUNT"].update_le(h.encoder_count, 4);
      packet["MEASUREMENT_ID"].update_le(h.measurement_id, 2);
      packet["STATUS"].update_le(h.status, 4);
      packet["FRAME_ID"].update_le(legacy ? p.frame_id : 0U, 2);
      if (h.valid) ++out.valid_columns;
    }
    for (const FieldSpec& f : kFields) {
      if (f.width(codec->layout()) == 0) continue;
      const int bytes_per_value = f.key == "REFLECTIVITY" ? era.packet_reflectivity_bytes : f.bytes;
      Md5& m = packet[std::string(f.key)];
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          m.update_le(f.value(p, static_cast<std::size_t>(c * rows + r)), bytes_per_value);
        }
      }
    }
    for (int w = 0; w < raw_words; ++w) {
      Md5& m = packet[std::string(kRawWordPrefix) + std::to_string(w + 1)];
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          const std::size_t at = pixel_offset(*codec, c, r) + static_cast<std::size_t>(w * 4);
          m.update(data.subspan(at, kRawWordBytes));
        }
      }
    }
    if (legacy) {
      constexpr std::size_t kReflectivitySlot = 4;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          legacy_refl16.update(data.subspan(pixel_offset(*codec, c, r) + kReflectivitySlot, 2));
        }
      }
    }
    // The SDK's batcher starts a new frame when the frame id changes.
    if (frame && p.frame_id != frame->frame_id()) {
      out.frames.push_back(frame->digest(era));
      frame.reset();
    }
    if (!frame) frame.emplace(*codec, meta.columns_per_frame);
    EXPECT_TRUE(frame->add(p));
  }
  if (frame) out.frames.push_back(frame->digest(era));
  if (assembler->flush(sweep)) out.sweeps.push_back(sweep);
  for (auto& [key, m] : packet) out.packet_hash[key] = m.hex_digest();
  if (legacy) out.legacy_u16_reflectivity = legacy_refl16.hex_digest();
  return out;
}

/// compute() on `base`.pcap with `base`.json, as the current SDK hashes it.
std::optional<Computed> compute(const std::string& base) {
  const auto meta = load_metadata(kPcapDir + base + ".json");
  EXPECT_TRUE(meta.has_value()) << (meta ? "" : meta.error());
  if (!meta) return std::nullopt;
  return compute(*meta, pcap_packets(base, *meta), kCurrentSdk);
}

std::optional<nlohmann::json> load_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  auto j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

std::optional<nlohmann::json> load_digest(const std::string& base) {
  return load_json(kPcapDir + base + "_digest.json");
}

/// Compares every key the SDK recorded; returns the number that matched.
int compare(const nlohmann::json& expected, const Digest& got, const std::string& where) {
  int matched = 0;
  for (const auto& [key, value] : expected.items()) {
    const auto it = got.find(key);
    if (it == got.end()) {
      ADD_FAILURE() << where << " " << key << ": not produced by the liod decoder";
      continue;
    }
    const std::string want = value.is_string() ? value.get<std::string>() : value.dump();
    EXPECT_EQ(it->second, want) << where << " " << key;
    if (it->second == want) ++matched;
  }
  return matched;
}

class OusterSdkDigest : public ::testing::TestWithParam<std::string> {};

TEST_P(OusterSdkDigest, EveryRecordedFieldDigestMatches) {
  const std::string& base = GetParam();
  if (!std::filesystem::exists(kPcapDir + base + ".pcap")) GTEST_SKIP() << "no real data";
  const auto expected = load_digest(base);
  ASSERT_TRUE(expected.has_value()) << base << "_digest.json unreadable";
  ASSERT_TRUE(expected->contains("packet_hash"));
  ASSERT_TRUE(expected->contains("scans"));
  const auto got = compute(base);
  ASSERT_TRUE(got.has_value());
  // PROVENANCE.txt: each capture holds 64 lidar packets of one complete 1024-column frame.
  EXPECT_EQ(got->lidar_packets, 64);
  EXPECT_EQ(got->valid_columns, 1024);

  const nlohmann::json& packet_hash = (*expected)["packet_hash"];
  const int packet_matched = compare(packet_hash, got->packet_hash, base + " packet_hash");
  EXPECT_EQ(packet_matched, static_cast<int>(packet_hash.size()));

  const nlohmann::json& scans = (*expected)["scans"];
  ASSERT_EQ(got->frames.size(), scans.size());
  int scan_keys = 0;
  int scan_matched = 0;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    scan_keys += static_cast<int>(scans[i].size());
    scan_matched += compare(scans[i], got->frames[i], base + " scan " + std::to_string(i));
  }
  EXPECT_EQ(scan_matched, scan_keys);
  RecordProperty("packet_keys_matched",
                 std::to_string(packet_matched) + "/" + std::to_string(packet_hash.size()));
  RecordProperty("scan_keys_matched",
                 std::to_string(scan_matched) + "/" + std::to_string(scan_keys));

  // liod's FrameAssembler sees the same single complete frame.
  ASSERT_EQ(got->sweeps.size(), scans.size());
  for (std::size_t i = 0; i < scans.size(); ++i) {
    EXPECT_EQ(std::to_string(got->sweeps[i].frame_id), scans[i]["FRAME_ID"].get<std::string>());
    EXPECT_TRUE(got->sweeps[i].complete);
  }
}

INSTANTIATE_TEST_SUITE_P(RealCaptures, OusterSdkDigest,
                         ::testing::Values("OS-2-32-U0_v2.0.0_1024x10",     // legacy-2.0
                                           "OS-1-32-G_v2.1.1_1024x10",      // legacy-2.1
                                           "OS-0-32-U1_v2.2.0_1024x10",     // dual-2.2
                                           "OS-2-128-U1_v2.3.0_1024x10",    // single-2.3
                                           "OS-0-128-U1_v2.3.0_1024x10"));  // low-data-rate-2.3

TEST(OusterSdkDigestLegacy, Firmware2ReflectivityIsTheLowByteOfItsSlot) {
  // drivers/FORMATS.md §2.3 marks LEGACY reflectivity as u16 (manual, older SDK) or 8 bits
  // (current SDK). The SDK's digests of these firmware 2.0 / 2.1 captures are of the 8-bit
  // reading; the 16-bit reading of the same bytes does not reproduce them (firmware 1.14: see
  // OusterSdkDigest2021).
  for (const std::string base : {"OS-2-32-U0_v2.0.0_1024x10", "OS-1-32-G_v2.1.1_1024x10"}) {
    SCOPED_TRACE(base);
    if (!std::filesystem::exists(kPcapDir + base + ".pcap")) GTEST_SKIP() << "no real data";
    const auto expected = load_digest(base);
    ASSERT_TRUE(expected.has_value());
    const auto got = compute(base);
    ASSERT_TRUE(got.has_value());
    ASSERT_FALSE(got->legacy_u16_reflectivity.empty());
    const std::string want = (*expected)["packet_hash"]["REFLECTIVITY"].get<std::string>();
    EXPECT_NE(got->legacy_u16_reflectivity, want);
    EXPECT_EQ(got->packet_hash.at("REFLECTIVITY"), want);
  }
}

// The 2021 SDK's digest (python/tests/data/os-992011000121_*, removed from the SDK in 16925d43):
// an OS-1-32-U0 on firmware 1.14 (LEGACY, 512x10), recorded as an SDK "bufstream": a 4-byte
// big-endian magic 0xBA615BAD, then records of [u16 LE length][bytes], each a lidar packet plus one
// trailing byte (the SDK read into a buffer one byte longer than a packet). 31 packets of frame
// 34266 (columns 0..495) and one of frame 34267 (columns 0..15). That SDK's scan iterator yielded a
// frame when the next one began, so its digest holds one scan: the partial frame 34266.
const std::string kHistoryDir =
    std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/history/python/tests/data/os-992011000121_";

std::optional<std::vector<std::vector<std::uint8_t>>> read_bufstream(const std::string& path,
                                                                     std::size_t packet_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  const std::vector<std::uint8_t> f((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
  constexpr std::array<std::uint8_t, 4> kMagic{0xBA, 0x61, 0x5B, 0xAD};
  if (f.size() < kMagic.size() || !std::equal(kMagic.begin(), kMagic.end(), f.begin())) {
    return std::nullopt;
  }
  std::vector<std::vector<std::uint8_t>> out;
  std::size_t pos = kMagic.size();
  while (pos + 2 <= f.size()) {
    const std::size_t n =
        static_cast<std::size_t>(f[pos]) | (static_cast<std::size_t>(f[pos + 1]) << 8U);
    pos += 2;
    if (pos + n > f.size() || n != packet_bytes + 1 || f[pos + packet_bytes] != 0)
      return std::nullopt;
    out.emplace_back(f.begin() + static_cast<std::ptrdiff_t>(pos),
                     f.begin() + static_cast<std::ptrdiff_t>(pos + packet_bytes));
    pos += n;
  }
  if (pos != f.size()) return std::nullopt;
  return out;
}

TEST(OusterSdkDigest2021, Firmware114BufstreamMatchesEveryRecordedField) {
  if (!std::filesystem::exists(kHistoryDir + "data.bin")) GTEST_SKIP() << "no real data";
  const auto meta = load_metadata(kHistoryDir + "meta.json");
  ASSERT_TRUE(meta.has_value()) << meta.error();
  EXPECT_EQ(meta->firmware_major, 1);
  auto codec = LidarPacketCodec::create(*meta);
  ASSERT_TRUE(codec.has_value()) << codec.error();
  EXPECT_EQ(codec->layout().reflectivity.width, 16);  // firmware 1.x: 16-bit reflectivity
  const auto packets =
      read_bufstream(kHistoryDir + "data.bin", static_cast<std::size_t>(codec->sizes().packet));
  ASSERT_TRUE(packets.has_value()) << "data.bin is not a bufstream of lidar packets";
  ASSERT_EQ(packets->size(), 32U);
  const auto expected = load_json(kHistoryDir + "digest.json");
  ASSERT_TRUE(expected.has_value());
  const auto got = compute(*meta, *packets, kSdk2021);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->lidar_packets, 32);

  const nlohmann::json& packet_hash = (*expected)["packet_hash"];
  const int packet_matched = compare(packet_hash, got->packet_hash, "2021 packet_hash");
  EXPECT_EQ(packet_matched, static_cast<int>(packet_hash.size()));

  // liod batches both frames; the 2021 SDK never yielded the trailing one.
  const nlohmann::json& scans = (*expected)["scans"];
  ASSERT_EQ(scans.size(), 1U);
  ASSERT_EQ(got->frames.size(), 2U);
  EXPECT_EQ(got->frames[0].at("FRAME_ID"), "34266");
  EXPECT_EQ(got->frames[1].at("FRAME_ID"), "34267");
  const int scan_matched = compare(scans[0], got->frames[0], "2021 scan 0");
  EXPECT_EQ(scan_matched, static_cast<int>(scans[0].size()));
  RecordProperty("packet_keys_matched",
                 std::to_string(packet_matched) + "/" + std::to_string(packet_hash.size()));
  RecordProperty("scan_keys_matched",
                 std::to_string(scan_matched) + "/" + std::to_string(scans[0].size()));

  // The FrameAssembler: frame 34266 partial (496 of 512 columns) when 34267 begins, then 34267.
  ASSERT_EQ(got->sweeps.size(), 2U);
  EXPECT_EQ(got->sweeps[0].frame_id, 34266U);
  EXPECT_FALSE(got->sweeps[0].complete);
  EXPECT_EQ(got->sweeps[0].columns_received, 496);
  EXPECT_EQ(got->sweeps[1].frame_id, 34267U);
  EXPECT_EQ(got->sweeps[1].columns_received, 16);
}

}  // namespace
