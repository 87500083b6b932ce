#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "unit/drivers/ouster/capture.hpp"

namespace {

using liod::drivers::Bytes;
using liod::drivers::ouster::FrameAssembler;
using liod::drivers::ouster::LidarPacket;
using liod::drivers::ouster::LidarPacketCodec;
using liod::drivers::ouster::load_metadata;
using liod::drivers::ouster::Metadata;
using liod::drivers::ouster::Sweep;

const std::string kPcapDir = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/";

constexpr int kRows = 8;
constexpr int kCols = 512;
constexpr int kColsPerPacket = 16;
constexpr int kPacketsPerFrame = kCols / kColsPerPacket;
constexpr std::uint64_t kT0_ns = 5'000'000'000ULL;
constexpr std::uint64_t kColumnDt_ns = 195'312ULL;  // 100 ms / 512

Metadata synthetic_meta() {
  Metadata m;
  m.udp_profile_lidar = "RNG19_RFL8_SIG16_NIR16";
  m.firmware_major = 3;
  m.pixels_per_column = kRows;
  m.columns_per_frame = kCols;
  m.columns_per_packet = kColsPerPacket;
  m.column_window = {0, kCols - 1};
  m.pixel_shift_by_row.assign(kRows, 0);
  for (int r = 0; r < kRows; ++r) {
    m.beam_altitude_angles_deg.push_back(8.0 - 2.0 * r);
    m.beam_azimuth_angles_deg.push_back(0.0);
  }
  m.beam_to_lidar_transform(0, 3) = 15.806;
  return m;
}

/// Encoded packets of one frame; every pixel has a return.
std::vector<std::vector<std::uint8_t>> make_frame(const Metadata& m, std::uint32_t frame_id) {
  auto codec = LidarPacketCodec::create(m);
  EXPECT_TRUE(codec.has_value());
  std::vector<std::vector<std::uint8_t>> out;
  LidarPacket p = codec->make_packet();
  p.frame_id = frame_id;
  std::fill(p.range_mm.begin(), p.range_mm.end(), 5000U);
  std::fill(p.reflectivity.begin(), p.reflectivity.end(), std::uint16_t{40});
  for (int k = 0; k < kPacketsPerFrame; ++k) {
    for (int c = 0; c < kColsPerPacket; ++c) {
      const auto mid = static_cast<std::uint16_t>(k * kColsPerPacket + c);
      p.columns[static_cast<std::size_t>(c)] = {
          kT0_ns + frame_id * 100'000'000ULL + mid * kColumnDt_ns, mid, true};
    }
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(codec->sizes().packet));
    EXPECT_TRUE(codec->encode(p, bytes));
    out.push_back(std::move(bytes));
  }
  return out;
}

TEST(OusterFrames, CleanFrameIsOneCompleteSweep) {
  const Metadata m = synthetic_meta();
  auto fa = FrameAssembler::create(m);
  ASSERT_TRUE(fa.has_value()) << fa.error();
  const auto pkts = make_frame(m, 10);
  Sweep s;
  for (int k = 0; k < kPacketsPerFrame; ++k) {
    const bool done = fa->add_packet(Bytes(pkts[static_cast<std::size_t>(k)]), s);
    EXPECT_EQ(done, k == kPacketsPerFrame - 1) << k;
  }
  EXPECT_TRUE(s.complete);
  EXPECT_EQ(s.frame_id, 10U);
  EXPECT_EQ(s.columns_received, kCols);
  EXPECT_EQ(s.points.size(), static_cast<std::size_t>(kCols * kRows));
  EXPECT_EQ(s.start_ns, static_cast<liod::StampNs>(kT0_ns + 10 * 100'000'000ULL));
  EXPECT_EQ(s.points.back().offset_ns, (kCols - 1) * kColumnDt_ns);
  EXPECT_EQ(s.points.front().offset_ns, 0U);
  EXPECT_EQ(fa->stats().lost_columns, 0U);
  EXPECT_FALSE(fa->flush(s));
}

TEST(OusterFrames, LostDuplicatedReorderedAndLatePacketsAreCounted) {
  const Metadata m = synthetic_meta();
  auto fa = FrameAssembler::create(m);
  ASSERT_TRUE(fa.has_value());
  auto f10 = make_frame(m, 10);
  const auto f11 = make_frame(m, 11);
  std::vector<std::vector<std::uint8_t>> stream;
  for (int k = 0; k < kPacketsPerFrame; ++k) {
    if (k == 5) continue;  // lost
    if (k == 9) {
      stream.push_back(f10[10]);  // 9 and 10 swapped
      stream.push_back(f10[9]);
      continue;
    }
    if (k == 10) continue;
    stream.push_back(f10[static_cast<std::size_t>(k)]);
    if (k == 7) stream.push_back(f10[7]);  // duplicated
  }
  std::vector<std::uint8_t> corrupt = f10[3];
  corrupt[100] ^= 0x40;
  stream.push_back(corrupt);
  stream.push_back(std::vector<std::uint8_t>(f10[0].begin(), f10[0].begin() + 40));  // truncated
  for (const auto& p : f11) stream.push_back(p);
  stream.push_back(f10[5]);  // the lost packet arrives after its frame ended
  std::vector<Sweep> sweeps;
  Sweep s;
  for (const auto& p : stream) {
    if (fa->add_packet(Bytes(p), s)) sweeps.push_back(s);
  }
  ASSERT_EQ(sweeps.size(), 2U);
  EXPECT_EQ(sweeps[0].frame_id, 10U);
  EXPECT_FALSE(sweeps[0].complete);
  EXPECT_EQ(sweeps[0].columns_received, kCols - kColsPerPacket);
  EXPECT_EQ(sweeps[0].points.size(), static_cast<std::size_t>((kCols - kColsPerPacket) * kRows));
  EXPECT_EQ(sweeps[1].frame_id, 11U);
  EXPECT_TRUE(sweeps[1].complete);
  const auto& st = fa->stats();
  EXPECT_EQ(st.lost_columns, static_cast<std::uint64_t>(kColsPerPacket));
  EXPECT_EQ(st.duplicate_columns, static_cast<std::uint64_t>(kColsPerPacket));
  EXPECT_EQ(st.reordered_packets, 1U);
  EXPECT_EQ(st.bad_packets, 2U);
  EXPECT_EQ(st.late_packets, 1U);
  EXPECT_EQ(st.partial_sweeps, 1U);
  EXPECT_EQ(st.sweeps, 2U);
}

TEST(OusterFrames, FrameIdWrapsAround) {
  const Metadata m = synthetic_meta();
  auto fa = FrameAssembler::create(m);
  ASSERT_TRUE(fa.has_value());
  const auto a = make_frame(m, 65535);
  const auto b = make_frame(m, 0);
  Sweep s;
  int sweeps = 0;
  for (int k = 0; k < kPacketsPerFrame / 2; ++k) {
    sweeps += fa->add_packet(Bytes(a[static_cast<std::size_t>(k)]), s) ? 1 : 0;
  }
  for (const auto& p : b) sweeps += fa->add_packet(Bytes(p), s) ? 1 : 0;
  EXPECT_EQ(sweeps, 2);
  EXPECT_EQ(s.frame_id, 0U);
  EXPECT_EQ(fa->stats().late_packets, 0U);
}

TEST(OusterFrames, WrappingColumnWindowSynthetic) {
  Metadata m = synthetic_meta();
  m.column_window = {370, 85};
  auto fa = FrameAssembler::create(m);
  ASSERT_TRUE(fa.has_value());
  EXPECT_EQ(fa->columns_in_window(), 512 - 370 + 86);
  Sweep s;
  int sweeps = 0;
  for (const auto& p : make_frame(m, 3)) sweeps += fa->add_packet(Bytes(p), s) ? 1 : 0;
  ASSERT_EQ(sweeps, 1);
  EXPECT_TRUE(s.complete);
  EXPECT_EQ(s.columns_received, 228);
  EXPECT_EQ(fa->stats().outside_window_columns, static_cast<std::uint64_t>(512 - 228));
  // Points run in column order from the window start (370), whose stamp is not the earliest.
  EXPECT_EQ(s.points.front().offset_ns, 370 * kColumnDt_ns);
  EXPECT_EQ(s.points.back().offset_ns, 85 * kColumnDt_ns);
}

struct RealCase {
  const char* pcap;
  const char* json;
  std::uint32_t frame_id;  ///< of the first sweep; later ones count up
  int columns;  ///< valid columns per sweep, counted in the capture with an independent script
  std::size_t sweeps;
  std::int64_t max_duration_ns;  ///< one revolution at the lidar_mode's rate
};

TEST(OusterFrames, RealCapturesAssembleIntoCompleteSweeps) {
  const RealCase cases[] = {
      {"OS-0-128-U1_v2.3.0_1024x10.pcap", "OS-0-128-U1_v2.3.0_1024x10.json", 1491, 1024, 1,
       100'000'000},
      {"windowed_frame1.pcap", "windowed_frame1_0.json", 1553, 256, 1, 100'000'000},
      {"windowed_frame2.pcap", "windowed_frame2_0.json", 1314, 228, 1, 100'000'000},
      {"OS-1-64_1024x10_fw20.pcap", "OS-1-64_sensor_config_reduced.json", 189, 1024, 1,
       100'000'000},
      {"OS-1-128_v2.3.0_1024x10_lb_n3.pcap", "OS-1-128_v2.3.0_1024x10.json", 1795, 1024, 3,
       100'000'000},
      {"OS-2-32-U0_v2.0.0_1024x10.pcap", "OS-2-32-U0_v2.0.0_1024x10.json", 5424, 1024, 1,
       50'000'000},  // metadata lidar_mode 1024x20
      {"OS-1-32-G_v2.1.1_1024x10.pcap", "OS-1-32-G_v2.1.1_1024x10.json", 638, 1024, 1, 100'000'000},
  };
  for (const RealCase& c : cases) {
    SCOPED_TRACE(c.pcap);
    if (!std::filesystem::exists(kPcapDir + c.pcap)) GTEST_SKIP();
    const auto m = load_metadata(kPcapDir + c.json);
    ASSERT_TRUE(m.has_value()) << m.error();
    auto fa = FrameAssembler::create(*m);
    ASSERT_TRUE(fa.has_value()) << fa.error();
    std::vector<Sweep> sweeps;
    Sweep s;
    for (const auto& p : liod::test::read_udp_payloads(kPcapDir + c.pcap)) {
      if (p.bytes.size() == 48) continue;  // IMU
      if (fa->add_packet(Bytes(p.bytes), s)) sweeps.push_back(s);
    }
    if (fa->flush(s)) sweeps.push_back(s);
    ASSERT_EQ(sweeps.size(), c.sweeps);
    for (std::size_t i = 0; i < sweeps.size(); ++i) {
      EXPECT_EQ(sweeps[i].frame_id, c.frame_id + i);
      EXPECT_TRUE(sweeps[i].complete);
      EXPECT_EQ(sweeps[i].columns_received, c.columns);
      EXPECT_FALSE(sweeps[i].points.empty());
      EXPECT_LT(sweeps[i].end_ns - sweeps[i].start_ns, c.max_duration_ns);
      EXPECT_GT(sweeps[i].end_ns - sweeps[i].start_ns,
                c.max_duration_ns * 9 / 10 * c.columns / 1024);
    }
    EXPECT_EQ(fa->stats().bad_packets, 0U);
    EXPECT_EQ(fa->stats().lost_columns, 0U);
  }
}

TEST(OusterFrames, CrcTestFrameThenPartialFrame) {
  if (!std::filesystem::exists(kPcapDir + "crc_test.pcap")) GTEST_SKIP();
  const auto m = load_metadata(kPcapDir + "crc_test.json");
  ASSERT_TRUE(m.has_value()) << m.error();
  auto fa = FrameAssembler::create(*m);
  ASSERT_TRUE(fa.has_value());
  std::vector<Sweep> sweeps;
  Sweep s;
  for (const auto& p : liod::test::read_udp_payloads(kPcapDir + "crc_test.pcap")) {
    if (p.bytes.size() == 48) continue;
    if (fa->add_packet(Bytes(p.bytes), s)) sweeps.push_back(s);
  }
  if (fa->flush(s)) sweeps.push_back(s);
  ASSERT_EQ(sweeps.size(), 2U);
  EXPECT_EQ(sweeps[0].frame_id, 254U);
  EXPECT_TRUE(sweeps[0].complete);
  EXPECT_EQ(sweeps[1].frame_id, 255U);
  EXPECT_FALSE(sweeps[1].complete);
  EXPECT_EQ(sweeps[1].columns_received, 2 * 16);
  EXPECT_EQ(fa->stats().lost_columns, static_cast<std::uint64_t>(512 - 32));
}

}  // namespace

namespace {

TEST(OusterFrames, BitFlippedLegacyStreamNeverCrashesAndStaysBounded) {
  // LEGACY packets carry no CRC: flipped frame ids, measurement ids and ranges reach the assembler.
  if (!std::filesystem::exists(kPcapDir + "OS-1-64_1024x10_fw20.pcap")) GTEST_SKIP();
  const auto m = load_metadata(kPcapDir + "OS-1-64_sensor_config_reduced.json");
  ASSERT_TRUE(m.has_value()) << m.error();
  auto fa = FrameAssembler::create(*m);
  ASSERT_TRUE(fa.has_value());
  std::vector<std::vector<std::uint8_t>> pkts;
  for (auto& p : liod::test::read_udp_payloads(kPcapDir + "OS-1-64_1024x10_fw20.pcap")) {
    if (p.bytes.size() == 12608) pkts.push_back(std::move(p.bytes));
  }
  ASSERT_EQ(pkts.size(), 64U);
  std::mt19937 rng(99);
  Sweep s;
  std::uint64_t points = 0;
  constexpr int kRounds = 4;
  for (int round = 0; round < kRounds; ++round) {
    for (auto p : pkts) {
      for (int f = 0; f < 8; ++f) {
        p[std::uniform_int_distribution<std::size_t>(0, p.size() - 1)(rng)] ^=
            static_cast<std::uint8_t>(1U << std::uniform_int_distribution<int>(0, 7)(rng));
      }
      if (fa->add_packet(Bytes(p), s)) {
        EXPECT_LE(s.points.size(), static_cast<std::size_t>(1024 * 64));
        EXPECT_LE(s.columns_received, s.columns_expected);
        points += s.points.size();
      }
    }
  }
  EXPECT_EQ(fa->stats().packets, static_cast<std::uint64_t>(kRounds * 64));
  EXPECT_GT(points, 0U);  // sparse flips leave most packets decodable
}

}  // namespace
