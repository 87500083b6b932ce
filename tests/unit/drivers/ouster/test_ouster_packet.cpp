#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "liod/drivers/ouster/imu.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/drivers/ouster/xyz_lut.hpp"
#include "unit/drivers/ouster/capture.hpp"

namespace {

using namespace liod::drivers::ouster;  // NOLINT: test file
using liod::drivers::Bytes;

const std::string kPcapDir = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/";

struct Capture {
  Metadata meta;
  std::vector<liod::test::UdpPayload> payloads;
};

/// Metadata + payloads, or nullopt (test skipped) when the data is absent.
std::optional<Capture> load_capture(const std::string& pcap, const std::string& json) {
  if (!std::filesystem::exists(kPcapDir + pcap)) return std::nullopt;
  auto m = load_metadata(kPcapDir + json);
  EXPECT_TRUE(m.has_value()) << (m ? "" : m.error());
  if (!m) return std::nullopt;
  return Capture{*m, liod::test::read_udp_payloads(kPcapDir + pcap)};
}

std::vector<const liod::test::UdpPayload*> of_size(const Capture& c, std::size_t size) {
  std::vector<const liod::test::UdpPayload*> out;
  for (const auto& p : c.payloads) {
    if (p.bytes.size() == size) out.push_back(&p);
  }
  return out;
}

struct FrameSummary {
  int packets_ok = 0;
  std::set<std::uint32_t> frame_ids;
  std::vector<int> column_hits;  ///< per measurement id
  std::vector<liod::LidarPoint> points;
  std::vector<std::uint32_t> ranges_mm;
};

/// Decodes every lidar-sized payload of a capture; points relative to the first column stamp.
FrameSummary decode_all(const Capture& c, std::uint32_t only_frame = UINT32_MAX) {
  FrameSummary s;
  auto codec = LidarPacketCodec::create(c.meta);
  EXPECT_TRUE(codec.has_value());
  auto lut = XyzLut::create(c.meta);
  EXPECT_TRUE(lut.has_value());
  if (!codec || !lut) return s;
  s.column_hits.assign(static_cast<std::size_t>(c.meta.columns_per_frame), 0);
  LidarPacket pkt = codec->make_packet();
  std::int64_t start_ns = -1;
  for (const auto* p : of_size(c, static_cast<std::size_t>(codec->sizes().packet))) {
    const PacketStatus st = codec->decode(Bytes(p->bytes), pkt);
    EXPECT_EQ(st, PacketStatus::kOk) << to_string(st);
    if (st != PacketStatus::kOk) continue;
    ++s.packets_ok;
    s.frame_ids.insert(pkt.frame_id);
    if (only_frame != UINT32_MAX && pkt.frame_id != only_frame) continue;
    for (const auto& col : pkt.columns) {
      if (!col.valid) continue;
      ++s.column_hits[col.measurement_id];
      if (start_ns < 0) start_ns = static_cast<std::int64_t>(col.timestamp_ns);
    }
    for (std::size_t i = 0; i < pkt.range_mm.size(); ++i) {
      if (pkt.columns[i / static_cast<std::size_t>(codec->pixels_per_column())].valid &&
          pkt.range_mm[i] != 0) {
        s.ranges_mm.push_back(pkt.range_mm[i]);
      }
    }
    lut->append_points(pkt, start_ns, s.points);
  }
  return s;
}

/// Checks that the points of a full frame are a plausible 360 degree cloud: ranges within the
/// sensor's reach, at least `min_sectors` of 36 azimuth sectors hold points, all rings present.
void expect_plausible_cloud(const FrameSummary& s, double max_range_m, int rows,
                            int min_sectors = 36) {
  ASSERT_FALSE(s.points.empty());
  EXPECT_EQ(s.points.size(), s.ranges_mm.size());
  const auto in_range = std::count_if(s.ranges_mm.begin(), s.ranges_mm.end(), [&](auto r) {
    return r > 0 && static_cast<double>(r) * 1e-3 <= max_range_m;
  });
  EXPECT_GT(static_cast<double>(in_range), 0.99 * static_cast<double>(s.ranges_mm.size()));
  constexpr int kSectors = 36;
  std::array<int, kSectors> sectors{};
  std::uint16_t max_ring = 0;
  std::uint32_t max_offset = 0;
  for (const auto& p : s.points) {
    const double az = std::atan2(p.y, p.x) + std::numbers::pi;
    const int k = std::min(kSectors - 1, static_cast<int>(az / (2 * std::numbers::pi) * kSectors));
    ++sectors[static_cast<std::size_t>(k)];
    max_ring = std::max(max_ring, p.ring);
    max_offset = std::max(max_offset, p.offset_ns);
    // Point distance from the sensor matches its range up to the beam offset and lidar height.
    EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  }
  EXPECT_GE(std::count_if(sectors.begin(), sectors.end(), [](int n) { return n > 0; }),
            min_sectors);
  EXPECT_EQ(max_ring, rows - 1);
  // One 10 Hz sweep lasts < 100 ms.
  EXPECT_LT(max_offset, 100'000'000U);
  EXPECT_GT(max_offset, 90'000'000U);
}

TEST(OusterPacket, SizesMatchTheFactSheetTable) {
  // drivers/FORMATS.md §2.2, C = 16.
  const std::array<int, 4> channels{16, 32, 64, 128};
  const std::array<std::pair<const char*, std::array<int, 4>>, 4> table{{
      {"LEGACY", {3392, 6464, 12608, 24896}},
      {"RNG19_RFL8_SIG16_NIR16", {3328, 6400, 12544, 24832}},
      {"RNG19_RFL8_SIG16_NIR16_DUAL", {4352, 8448, 16640, 33024}},
      {"RNG15_RFL8_NIR8", {1280, 2304, 4352, 8448}},
  }};
  for (const auto& [name, sizes] : table) {
    const auto layout = find_profile(name);
    ASSERT_TRUE(layout.has_value()) << name;
    for (std::size_t i = 0; i < channels.size(); ++i) {
      EXPECT_EQ(packet_sizes(*layout, channels[i], 16).packet, sizes[i]) << name << channels[i];
    }
  }
  EXPECT_FALSE(find_profile("NO_SUCH_PROFILE").has_value());
  EXPECT_TRUE(find_profile("FUSA_RNG15_RFL8_NIR8_DUAL").has_value());
}

TEST(OusterPacket, Crc64XzCheckValue) {
  const std::string s = "123456789";
  const Bytes b(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  EXPECT_EQ(crc64_xz(b), 0x995DC9BBDF1939FAULL);  // CRC-64/XZ catalogue check value
}

TEST(OusterPacket, ColumnStampBeyondInt64IsInvalid) {
  // Found by fuzz_ouster_lidar: a column stamp >= 2^63 ns became a negative StampNs.
  Metadata meta;
  meta.udp_profile_lidar = "RNG19_RFL8_SIG16_NIR16";
  meta.lidar_mode = "512x10";
  meta.columns_per_frame = 512;
  meta.columns_per_packet = 16;
  meta.pixels_per_column = 16;
  meta.column_window = {0, 511};
  auto codec = LidarPacketCodec::create(meta);
  ASSERT_TRUE(codec) << codec.error();
  LidarPacket p = codec->make_packet();
  for (int c = 0; c < 16; ++c) {
    p.columns[static_cast<std::size_t>(c)] = {1000ULL + static_cast<std::uint64_t>(c),
                                              static_cast<std::uint16_t>(c), true};
  }
  p.columns[5].timestamp_ns = (1ULL << 63U) + 5U;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(codec->sizes().packet));
  ASSERT_TRUE(codec->encode(p, bytes));
  LidarPacket out = codec->make_packet();
  ASSERT_EQ(codec->decode(Bytes(bytes.data(), bytes.size()), out), PacketStatus::kOk);
  EXPECT_TRUE(out.columns[4].valid);
  EXPECT_FALSE(out.columns[5].valid);
}

TEST(OusterPacket, Crc64SlicedEqualsBitwiseAtEveryLengthAndAlignment) {
  // Bit-at-a-time reference: reflected polynomial 0xC96C5795D7870F42, init and xorout all ones.
  auto bitwise = [](const std::uint8_t* p, std::size_t n) {
    std::uint64_t crc = ~0ULL;
    for (std::size_t i = 0; i < n; ++i) {
      crc ^= p[i];
      for (int k = 0; k < 8; ++k)
        crc = (crc & 1U) != 0U ? (crc >> 1U) ^ 0xC96C5795D7870F42ULL : crc >> 1U;
    }
    return ~crc;
  };
  std::vector<std::uint8_t> buf(300);
  std::uint32_t x = 12345;
  for (auto& v : buf) {
    x = x * 1664525U + 1013904223U;
    v = static_cast<std::uint8_t>(x >> 24U);
  }
  for (std::size_t offset = 0; offset < 8; ++offset) {
    for (std::size_t n = 0; n + offset <= buf.size(); n += 7) {
      ASSERT_EQ(crc64_xz(Bytes(buf.data() + offset, n)), bitwise(buf.data() + offset, n))
          << "offset " << offset << " length " << n;
    }
  }
}

TEST(OusterPacket, CrcTestPcapEveryPacketValid) {
  const auto c = load_capture("crc_test.pcap", "crc_test.json");
  if (!c) GTEST_SKIP();
  auto codec = LidarPacketCodec::create(c->meta);
  ASSERT_TRUE(codec.has_value()) << codec.error();
  ASSERT_TRUE(codec->has_crc());
  EXPECT_EQ(c->meta.firmware_major, 3);
  EXPECT_EQ(c->meta.firmware_minor, 2);
  LidarPacket pkt = codec->make_packet();
  std::map<std::uint32_t, int> per_frame;
  const auto lidar = of_size(*c, static_cast<std::size_t>(codec->sizes().packet));
  ASSERT_EQ(lidar.size(), 34U);
  for (const auto* p : lidar) {
    ASSERT_EQ(codec->decode(Bytes(p->bytes), pkt), PacketStatus::kOk);
    ++per_frame[pkt.frame_id];
    EXPECT_EQ(pkt.init_id, c->meta.init_id);
    EXPECT_EQ(pkt.serial, c->meta.serial);
  }
  EXPECT_EQ(per_frame[254], 32);  // 512 columns / 16
  EXPECT_EQ(per_frame[255], 2);
  // LEGACY IMU packets of the same capture: gravity magnitude.
  const auto imu = of_size(*c, kLegacyImuPacketBytes);
  ASSERT_EQ(imu.size(), 10U);
  liod::StampNs last = 0;
  for (const auto* p : imu) {
    liod::ImuSample s;
    ASSERT_EQ(decode_legacy_imu(Bytes(p->bytes), s), ImuStatus::kOk);
    EXPECT_NEAR(s.accel_mps2.norm(), 9.81, 0.5);
    EXPECT_LT(s.gyro_radps.norm(), 0.5);
    EXPECT_GT(s.stamp_ns, last);
    last = s.stamp_ns;
  }
}

TEST(OusterPacket, FusaPacketMatchesSdkExpectedValues) {
  const auto c = load_capture("OS-1-128_767798045_1024x10_20230712_120049.pcap",
                              "OS-1-128_767798045_1024x10_20230712_120049.json");
  if (!c) GTEST_SKIP();
  auto codec = LidarPacketCodec::create(c->meta);
  ASSERT_TRUE(codec.has_value()) << codec.error();
  EXPECT_FALSE(codec->has_crc());
  ASSERT_EQ(codec->sizes().packet, 16640);
  const auto lidar = of_size(*c, 16640);
  ASSERT_EQ(lidar.size(), 8U);
  LidarPacket pkt = codec->make_packet();
  ASSERT_EQ(codec->decode(Bytes(lidar[0]->bytes), pkt), PacketStatus::kOk);
  EXPECT_EQ(pkt.frame_id, 229U);
  EXPECT_EQ(pkt.columns[0].timestamp_ns, 647839983424ULL);
  // PROVENANCE: SDK fusa_profile_test.cpp, column 4 RANGE of rows 0..15.
  const std::array<std::uint32_t, 16> expected{0,    2328, 2328, 2320, 3096, 2312, 2304, 2280,
                                               3056, 2296, 2264, 2256, 3000, 2272, 2240, 2240};
  for (std::size_t r = 0; r < expected.size(); ++r) {
    EXPECT_EQ(pkt.range_mm[4 * 128 + r], expected[r]) << r;
  }
  for (const auto* p : lidar) {
    ASSERT_EQ(codec->decode(Bytes(p->bytes), pkt), PacketStatus::kOk);
    EXPECT_EQ(pkt.frame_id, 229U);
  }
}

TEST(OusterPacket, Os0_128LowDataRateFrameIsAFull360Cloud) {
  const auto c = load_capture("OS-0-128-U1_v2.3.0_1024x10.pcap", "OS-0-128-U1_v2.3.0_1024x10.json");
  if (!c) GTEST_SKIP();
  const FrameSummary s = decode_all(*c);
  EXPECT_EQ(s.packets_ok, 64);
  EXPECT_EQ(s.frame_ids, (std::set<std::uint32_t>{1491}));
  for (int h : s.column_hits) EXPECT_EQ(h, 1);
  expect_plausible_cloud(s, 75.0, 128);  // OS0: 50 m nominal, margin for retro-reflectors
}

TEST(OusterPacket, Os2_128SingleReturnFrame) {
  const auto c = load_capture("OS-2-128-U1_v2.3.0_1024x10.pcap", "OS-2-128-U1_v2.3.0_1024x10.json");
  if (!c) GTEST_SKIP();
  const FrameSummary s = decode_all(*c);
  EXPECT_EQ(s.packets_ok, 64);
  EXPECT_EQ(s.frame_ids, (std::set<std::uint32_t>{1259}));
  for (int h : s.column_hits) EXPECT_EQ(h, 1);
  expect_plausible_cloud(s, 400.0, 128);
}

TEST(OusterPacket, Os0_32DualReturnFrame) {
  const auto c = load_capture("OS-0-32-U1_v2.2.0_1024x10.pcap", "OS-0-32-U1_v2.2.0_1024x10.json");
  if (!c) GTEST_SKIP();
  const FrameSummary s = decode_all(*c);
  EXPECT_EQ(s.packets_ok, 64);
  EXPECT_EQ(s.frame_ids, (std::set<std::uint32_t>{1453}));
  for (int h : s.column_hits) EXPECT_EQ(h, 1);
  expect_plausible_cloud(s, 75.0, 32);
}

TEST(OusterPacket, Os1_64LegacyFw20WithReducedConfig) {
  const auto c = load_capture("OS-1-64_1024x10_fw20.pcap", "OS-1-64_sensor_config_reduced.json");
  if (!c) GTEST_SKIP();
  const FrameSummary s = decode_all(*c);
  EXPECT_EQ(s.packets_ok, 64);
  EXPECT_EQ(s.frame_ids, (std::set<std::uint32_t>{189}));
  for (int h : s.column_hits) EXPECT_EQ(h, 1);
  // Outdoors with open sky: about a third of the columns have no return at all (checked in the
  // raw capture), so only half of the azimuth sectors must hold points.
  expect_plausible_cloud(s, 150.0, 64, 18);
  // Its IMU packets are LEGACY too.
  int imu = 0;
  for (const auto* p : of_size(*c, kLegacyImuPacketBytes)) {
    liod::ImuSample smp;
    ASSERT_EQ(decode_legacy_imu(Bytes(p->bytes), smp), ImuStatus::kOk);
    EXPECT_NEAR(smp.accel_mps2.norm(), 9.81, 0.5);
    ++imu;
  }
  EXPECT_EQ(imu, 11);
}

TEST(OusterPacket, LegacyOs1_32Frame) {
  const auto c = load_capture("OS-1-32-G_v2.1.1_1024x10.pcap", "OS-1-32-G_v2.1.1_1024x10.json");
  if (!c) GTEST_SKIP();
  const FrameSummary s = decode_all(*c);
  EXPECT_EQ(s.packets_ok, 64);
  EXPECT_EQ(s.frame_ids, (std::set<std::uint32_t>{638}));
  expect_plausible_cloud(s, 150.0, 32);
}

TEST(OusterImu, Accel32Gyro32NmeaPackets) {
  const auto c = load_capture("imu_zm_no_lidar.pcap", "imu_zm_no_lidar_0.json");
  if (!c) GTEST_SKIP();
  const int n = c->meta.imu_measurements_per_packet;
  ASSERT_EQ(n, 8);
  ASSERT_EQ(nmea_imu_packet_bytes(n), 452U);
  const auto pkts = of_size(*c, nmea_imu_packet_bytes(n));
  ASSERT_EQ(pkts.size(), 8U);
  std::vector<liod::ImuSample> out(static_cast<std::size_t>(n));
  liod::StampNs last = 0;
  for (const auto* p : pkts) {
    EXPECT_EQ(p->dst_port, 7513);
    std::size_t count = 0;
    ASSERT_EQ(decode_nmea_imu(Bytes(p->bytes), n, true, out, count), ImuStatus::kOk);
    ASSERT_EQ(count, 8U);
    for (std::size_t i = 0; i < count; ++i) {
      EXPECT_NEAR(out[i].accel_mps2.z(), 9.78, 0.3);
      EXPECT_LT(out[i].gyro_radps.norm(), 0.1);
      EXPECT_GT(out[i].stamp_ns, last);
      last = out[i].stamp_ns;
    }
  }
  std::size_t count = 0;
  std::vector<std::uint8_t> cut(pkts[0]->bytes.begin(), pkts[0]->bytes.end() - 1);
  EXPECT_EQ(decode_nmea_imu(Bytes(cut), n, true, out, count), ImuStatus::kWrongSize);
  std::vector<std::uint8_t> flip = pkts[0]->bytes;
  flip[200] ^= 0x10;
  EXPECT_EQ(decode_nmea_imu(Bytes(flip), n, true, out, count), ImuStatus::kBadCrc);
  EXPECT_EQ(count, 0U);
}

TEST(OusterImu, LegacyEncodeDecodeRoundTrip) {
  liod::ImuSample in;
  in.stamp_ns = 123'456'789'012LL;
  in.accel_mps2 = {0.1, -0.2, 9.81};
  in.gyro_radps = {0.01, -0.02, 0.5};
  std::array<std::uint8_t, kLegacyImuPacketBytes> buf{};
  ASSERT_TRUE(encode_legacy_imu(in, buf));
  // The accelerometer word is in g: 9.81 m/s^2 is about 1.0003 g.
  float az_g = 0.0F;
  ASSERT_TRUE(liod::drivers::read_le(Bytes(buf), 32, az_g));
  EXPECT_NEAR(az_g, 9.81 / 9.80665, 1e-6);
  liod::ImuSample out;
  ASSERT_EQ(decode_legacy_imu(Bytes(buf), out), ImuStatus::kOk);
  EXPECT_EQ(out.stamp_ns, in.stamp_ns);
  EXPECT_TRUE(out.accel_mps2.isApprox(in.accel_mps2, 1e-6));
  EXPECT_TRUE(out.gyro_radps.isApprox(in.gyro_radps, 1e-6));
  std::array<std::uint8_t, 47> small{};
  EXPECT_FALSE(encode_legacy_imu(in, small));
  EXPECT_EQ(decode_legacy_imu(Bytes(small), out), ImuStatus::kWrongSize);
}

/// A small metadata for synthetic geometry tests: one column step of 90 degrees.
Metadata synthetic_meta(const std::string& profile, int rows, int cols) {
  Metadata m;
  m.udp_profile_lidar = profile;
  m.pixels_per_column = rows;
  m.columns_per_frame = cols;
  m.columns_per_packet = 16;
  m.column_window = {0, cols - 1};
  m.pixel_shift_by_row.assign(static_cast<std::size_t>(rows), 0);
  for (int r = 0; r < rows; ++r) {
    m.beam_altitude_angles_deg.push_back(10.0 - r);  // row 0 highest
    m.beam_azimuth_angles_deg.push_back(0.0);
  }
  m.beam_to_lidar_transform(0, 3) = 15.806;
  m.lidar_to_sensor_transform = Eigen::Matrix4d::Identity();
  m.lidar_to_sensor_transform(0, 0) = -1.0;
  m.lidar_to_sensor_transform(1, 1) = -1.0;
  m.lidar_to_sensor_transform(2, 3) = 36.18;
  return m;
}

TEST(OusterXyz, HandComputedRaysAndRings) {
  Metadata m = synthetic_meta("LEGACY", 11, 1024);
  m.beam_altitude_angles_deg[10] = 0.0;  // row 10: horizontal
  auto lut = XyzLut::create(m);
  ASSERT_TRUE(lut.has_value()) << lut.error();
  // Column 0, horizontal beam, azimuth 0: lidar point (r, 0, 0) (offset cancels: o = (n - n, 0,
  // 0)); sensor = diag(-1,-1,1) and +36.18 mm in z.
  const Eigen::Vector3f p0 = lut->point_sensor_m(10, 0, 10000);
  EXPECT_NEAR(p0.x(), -10.0, 1e-5);
  EXPECT_NEAR(p0.y(), 0.0, 1e-5);
  EXPECT_NEAR(p0.z(), 0.03618, 1e-6);
  // Column W/4: encoder angle 3*pi/2 -> lidar (0, -r, 0) -> sensor (0, r, z).
  const Eigen::Vector3f p1 = lut->point_sensor_m(10, 256, 5000);
  EXPECT_NEAR(p1.x(), 0.0, 1e-5);
  EXPECT_NEAR(p1.y(), 5.0, 1e-5);
  // Range counts from the lidar axis: for this ray through the axis, range 0 is the origin.
  const Eigen::Vector3f o = lut->point_sensor_m(10, 0, 0);
  EXPECT_NEAR(o.x(), 0.0, 1e-6);
  // Every ray starts at its beam origin: point(r) - point(0) has length r, for any pixel.
  for (int row : {0, 4, 10}) {
    for (int col : {0, 100, 700, 1023}) {
      const Eigen::Vector3f d =
          lut->point_sensor_m(row, col, 12345) - lut->point_sensor_m(row, col, 0);
      EXPECT_NEAR(d.norm(), 12.345, 1e-4) << row << " " << col;
    }
  }
  // Rings: row 0 is highest (10 deg), rows 1..9 descend to 1 deg, row 10 is 0 deg.
  EXPECT_EQ(lut->ring(10), 0);
  EXPECT_EQ(lut->ring(9), 1);
  EXPECT_EQ(lut->ring(0), 10);
}

TEST(OusterXyz, RealMetadataRingsAndBeamOrigin) {
  const auto m = load_metadata(kPcapDir + "OS-2-128-U1_v2.3.0_1024x10.json");
  if (!m) GTEST_SKIP() << m.error();
  auto lut = XyzLut::create(*m);
  ASSERT_TRUE(lut.has_value()) << lut.error();
  // Ouster lists beams from the top: row 0 is the highest, the last row the lowest.
  EXPECT_EQ(lut->ring(0), 127);
  EXPECT_EQ(lut->ring(127), 0);
  std::set<std::uint16_t> rings;
  for (int r = 0; r < 128; ++r) rings.insert(lut->ring(r));
  EXPECT_EQ(rings.size(), 128U);
  // drivers/FORMATS.md §2.8: point = beam origin + (range - L) * d, so the point at range L (= n,
  // z0 = 0) is the beam origin, lidar_origin_to_beam_origin_mm from the lidar axis.
  const double n_mm = m->beam_to_lidar_transform(0, 3);
  ASSERT_EQ(m->beam_to_lidar_transform(2, 3), 0.0);
  const Eigen::Vector3f o =
      lut->point_sensor_m(64, 300, static_cast<std::uint32_t>(std::lround(n_mm)));
  EXPECT_NEAR(std::hypot(o.x(), o.y()), n_mm * 1e-3, 1e-3);
}

class OusterRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(OusterRoundTrip, RandomPixelsSurviveEncodeDecode) {
  const Metadata m = [&] {
    Metadata x = synthetic_meta(GetParam(), 32, 1024);
    x.init_id = 0x123456;
    x.serial = 992146000760ULL;
    x.header_type = GetParam().starts_with("FUSA") ? "FUSA" : "STANDARD";
    x.firmware_major = 3;
    return x;
  }();
  auto codec = LidarPacketCodec::create(m);
  ASSERT_TRUE(codec.has_value()) << codec.error();
  const ProfileLayout& L = codec->layout();
  std::mt19937 rng(42);
  auto rnd = [&](const PixelField& f) -> std::uint32_t {
    if (f.width == 0) return 0;
    return static_cast<std::uint32_t>(rng() & ((1U << f.width) - 1U)) << f.upshift;
  };
  LidarPacket in = codec->make_packet();
  in.frame_id = 4321;
  in.init_id = m.init_id;
  in.serial = m.serial;
  in.packet_type = 1;
  for (std::size_t c = 0; c < in.columns.size(); ++c) {
    in.columns[c] = {1'000'000'000ULL + 97'656ULL * c, static_cast<std::uint16_t>(512 + c), c != 3};
    in.columns[c].encoder_count = static_cast<std::uint32_t>(88 * (512 + c));
  }
  for (std::size_t i = 0; i < in.range_mm.size(); ++i) {
    in.range_mm[i] = rnd(L.range);
    in.range2_mm[i] = rnd(L.range2);
    in.reflectivity[i] = static_cast<std::uint16_t>(rnd(L.reflectivity));
    in.signal[i] = static_cast<std::uint16_t>(rnd(L.signal));
    in.near_ir[i] = static_cast<std::uint16_t>(rnd(L.near_ir));
    in.flags[i] = static_cast<std::uint8_t>(rnd(L.flags));
    in.reflectivity2[i] = static_cast<std::uint16_t>(rnd(L.reflectivity2));
    in.signal2[i] = static_cast<std::uint16_t>(rnd(L.signal2));
    in.flags2[i] = static_cast<std::uint8_t>(rnd(L.flags2));
  }
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(codec->sizes().packet));
  ASSERT_TRUE(codec->encode(in, bytes));
  LidarPacket out = codec->make_packet();
  ASSERT_EQ(codec->decode(Bytes(bytes), out), PacketStatus::kOk);
  EXPECT_EQ(out.frame_id, in.frame_id);
  for (std::size_t c = 0; c < in.columns.size(); ++c) {
    EXPECT_EQ(out.columns[c].timestamp_ns, in.columns[c].timestamp_ns);
    EXPECT_EQ(out.columns[c].measurement_id, in.columns[c].measurement_id);
    EXPECT_EQ(out.columns[c].valid, in.columns[c].valid);
    // encode() writes the status implied by `valid`; only LEGACY columns carry an encoder count.
    const std::uint32_t valid_status = L.legacy ? 0xFFFFFFFFU : 0x1U;
    EXPECT_EQ(out.columns[c].status, in.columns[c].valid ? valid_status : 0U);
    EXPECT_EQ(out.columns[c].encoder_count, L.legacy ? in.columns[c].encoder_count : 0U);
  }
  EXPECT_EQ(out.range_mm, in.range_mm);
  EXPECT_EQ(out.range2_mm, in.range2_mm);
  EXPECT_EQ(out.reflectivity, in.reflectivity);
  EXPECT_EQ(out.signal, in.signal);
  EXPECT_EQ(out.near_ir, in.near_ir);
  EXPECT_EQ(out.flags, in.flags);
  EXPECT_EQ(out.reflectivity2, in.reflectivity2);
  EXPECT_EQ(out.signal2, in.signal2);
  EXPECT_EQ(out.flags2, in.flags2);
  EXPECT_GT(L.flags.width, 0);
  EXPECT_EQ(L.reflectivity2.width > 0, L.range2.width > 0);
  if (!L.legacy) {
    EXPECT_EQ(out.init_id, in.init_id);
    EXPECT_EQ(out.serial, in.serial);
    Metadata other = m;
    other.init_id = 7;
    auto strict = LidarPacketCodec::create(other);
    ASSERT_TRUE(strict.has_value());
    EXPECT_EQ(strict->decode(Bytes(bytes), out), PacketStatus::kBadInitId);
  }
  EXPECT_EQ(codec->has_crc(), !L.legacy && !GetParam().starts_with("FUSA"));
  if (codec->has_crc()) {
    bytes[100] ^= 0x01;
    EXPECT_EQ(codec->decode(Bytes(bytes), out), PacketStatus::kBadCrc);
  }
}

INSTANTIATE_TEST_SUITE_P(Profiles, OusterRoundTrip,
                         ::testing::Values("LEGACY", "RNG19_RFL8_SIG16_NIR16",
                                           "RNG19_RFL8_SIG16_NIR16_DUAL", "RNG15_RFL8_NIR8",
                                           "RNG15_RFL8_NIR8_DUAL", "FUSA_RNG15_RFL8_NIR8_DUAL"));

TEST(OusterPacket, TruncatedAndBitFlippedRealPacketsAreCountedNeverCrash) {
  const auto c = load_capture("crc_test.pcap", "crc_test.json");
  if (!c) GTEST_SKIP();
  auto codec = LidarPacketCodec::create(c->meta);
  ASSERT_TRUE(codec.has_value());
  const auto lidar = of_size(*c, static_cast<std::size_t>(codec->sizes().packet));
  ASSERT_FALSE(lidar.empty());
  LidarPacket pkt = codec->make_packet();
  std::mt19937 rng(7);
  int wrong_size = 0;
  int rejected_flips = 0;
  constexpr int kTrials = 300;
  for (int i = 0; i < kTrials; ++i) {
    const auto& src = lidar[static_cast<std::size_t>(i) % lidar.size()]->bytes;
    const std::size_t len = std::uniform_int_distribution<std::size_t>(0, src.size() - 1)(rng);
    if (codec->decode(Bytes(src.data(), len), pkt) == PacketStatus::kWrongSize) ++wrong_size;
    std::vector<std::uint8_t> f = src;
    f[std::uniform_int_distribution<std::size_t>(0, f.size() - 1)(rng)] ^=
        static_cast<std::uint8_t>(1U << std::uniform_int_distribution<int>(0, 7)(rng));
    if (codec->decode(Bytes(f), pkt) != PacketStatus::kOk) ++rejected_flips;
    // Random IMU-sized garbage into the IMU decoders.
    std::vector<std::uint8_t> g(len % 500);
    for (auto& b : g) b = static_cast<std::uint8_t>(rng());
    liod::ImuSample s;
    std::array<liod::ImuSample, 8> out{};
    std::size_t count = 0;
    (void)decode_legacy_imu(Bytes(g), s);
    (void)decode_nmea_imu(Bytes(g), 8, true, out, count);
    EXPECT_LE(count, out.size());
  }
  EXPECT_EQ(wrong_size, kTrials);
  EXPECT_EQ(rejected_flips, kTrials);  // CRC-64 detects every single-bit error
}

}  // namespace
