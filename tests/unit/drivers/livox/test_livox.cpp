/// @file test_livox.cpp
/// Livox SDK2 packets: CRC check values, hand-built packets field by field, the point formats,
/// IMU records, sweep cutting and stream counters, decode(encode(x)) on a simulated Mid-360
/// sequence, and mutated packets (truncations, bit flips) that must be counted, not crash.

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string_view>
#include <vector>

#include "liod/drivers/livox/livox.hpp"
#include "liod/sim/simulation.hpp"

namespace liod::drivers::livox {
namespace {

using Packet = std::vector<std::uint8_t>;

Bytes ascii(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

void put_u16(Packet& p, std::size_t at, std::uint16_t v) {
  p[at] = static_cast<std::uint8_t>(v & 0xFF);
  p[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(Packet& p, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[at + i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}
void put_u64(Packet& p, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[at + i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}
void put_i32(Packet& p, std::size_t at, std::int32_t v) {
  put_u32(p, at, static_cast<std::uint32_t>(v));
}
void put_i16(Packet& p, std::size_t at, std::int16_t v) {
  put_u16(p, at, static_cast<std::uint16_t>(v));
}
void put_f32(Packet& p, std::size_t at, float v) {
  put_u32(p, at, std::bit_cast<std::uint32_t>(v));
}
std::uint16_t get_u16(const Packet& p, std::size_t at) {
  return static_cast<std::uint16_t>(p[at] | (p[at + 1] << 8));
}
std::uint64_t get_u64(const Packet& p, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[at + i];
  return v;
}

/// Recomputes the crc32 field after a test edited the packet.
void reseal(Packet& p) {
  put_u32(p, 24, packet_crc32(p));
}

/// A packet header written byte by byte from the sheet's offsets (not by the encoder).
Packet make_header(std::uint8_t data_type, std::uint16_t dot_num, std::size_t rec,
                   std::uint16_t time_interval, std::uint16_t udp_cnt, std::uint64_t stamp) {
  Packet p(36 + rec * dot_num, 0);
  p[0] = 0x05;                                          // version
  put_u16(p, 1, static_cast<std::uint16_t>(p.size()));  // length
  put_u16(p, 3, time_interval);
  put_u16(p, 5, dot_num);
  put_u16(p, 7, udp_cnt);
  p[9] = 0x2A;  // frame_cnt
  p[10] = data_type;
  p[11] = 0x01;                                       // time_type PTP
  for (std::size_t i = 12; i < 24; ++i) p[i] = 0xEE;  // reserved bytes: ignored
  put_u64(p, 28, stamp);
  return p;
}

TEST(LivoxCrc, StandardCheckValues) {
  // The catalogue check value of each algorithm is its CRC of the ASCII string "123456789".
  EXPECT_EQ(crc32_iso_hdlc(ascii("123456789")), 0xCBF43926U);
  EXPECT_EQ(crc16_ccitt_false(ascii("123456789")), 0x29B1U);
  EXPECT_EQ(crc32_iso_hdlc({}), 0x00000000U);
  EXPECT_EQ(crc16_ccitt_false({}), 0xFFFFU);
  // zlib's well-known CRC-32 of "The quick brown fox jumps over the lazy dog".
  EXPECT_EQ(crc32_iso_hdlc(ascii("The quick brown fox jumps over the lazy dog")), 0x414FA339U);
  // The 8-byte-at-a-time path against a bitwise reference at every length and alignment.
  std::mt19937 rng(5);
  std::vector<std::uint8_t> data(300);
  for (auto& b : data) b = static_cast<std::uint8_t>(rng());
  auto bitwise = [](Bytes d) {
    std::uint32_t crc = 0xFFFFFFFFU;
    for (const std::uint8_t byte : d) {
      crc ^= byte;
      for (int k = 0; k < 8; ++k) crc = (crc & 1U) != 0 ? (crc >> 1) ^ 0xEDB88320U : crc >> 1;
    }
    return crc ^ 0xFFFFFFFFU;
  };
  for (std::size_t start = 0; start < 9; ++start) {
    for (std::size_t len = 0; start + len <= data.size(); len += 7) {
      const Bytes d = Bytes(data).subspan(start, len);
      ASSERT_EQ(crc32_iso_hdlc(d), bitwise(d)) << start << " " << len;
    }
  }
}

TEST(LivoxHeader, EveryFieldOfAHandBuiltCartesianHighPacket) {
  const std::uint64_t stamp = 1'700'000'000'123'456'789ULL;
  Packet p = make_header(0x01, 3, 14, 150, 0xBEEF, stamp);
  // Record 0: (-1234, 5678, 91011) mm, reflectivity 200, tag 0x10.
  put_i32(p, 36, -1234);
  put_i32(p, 40, 5678);
  put_i32(p, 44, 91011);
  p[48] = 200;
  p[49] = 0x10;
  // Record 1: zero point (no return).
  // Record 2: (1, -2, 3) mm, reflectivity 7, tag 0x05.
  put_i32(p, 64, 1);
  put_i32(p, 68, -2);
  put_i32(p, 72, 3);
  p[76] = 7;
  p[77] = 0x05;
  put_u32(p, 24, crc32_iso_hdlc(Bytes(p).subspan(28)));

  PacketHeader h;
  ASSERT_EQ(parse_header(p, h), PacketStatus::kOk);
  EXPECT_EQ(h.version, 0x05);
  EXPECT_EQ(h.length, 36 + 3 * 14);
  EXPECT_EQ(h.time_interval_0p1us, 150);
  EXPECT_EQ(h.dot_num, 3);
  EXPECT_EQ(h.udp_cnt, 0xBEEF);
  EXPECT_EQ(h.frame_cnt, 0x2A);
  EXPECT_EQ(h.data_type, 0x01);
  EXPECT_EQ(h.time_type, 0x01);
  EXPECT_EQ(h.crc32, crc32_iso_hdlc(Bytes(p).subspan(28)));
  EXPECT_EQ(h.timestamp_ns, static_cast<StampNs>(stamp));

  DecoderConfig config;
  config.crc = CrcPolicy::kEnforce;
  std::vector<Point> pts;
  DecodeCounts counts;
  ASSERT_EQ(decode_points(p, config, pts, nullptr, &counts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 2U);
  EXPECT_EQ(counts.zero_points, 1U);
  EXPECT_FALSE(counts.crc_mismatch);
  EXPECT_FLOAT_EQ(pts[0].x, -1.234F);
  EXPECT_FLOAT_EQ(pts[0].y, 5.678F);
  EXPECT_FLOAT_EQ(pts[0].z, 91.011F);
  EXPECT_EQ(pts[0].reflectivity, 200);
  EXPECT_EQ(pts[0].tag, 0x10);
  EXPECT_EQ(pts[0].line, 0);
  EXPECT_EQ(pts[0].index, 0);
  // 150 x 0.1 us = 15 us over 3 points: 5 us apart.
  EXPECT_EQ(pts[0].stamp_ns, static_cast<StampNs>(stamp));
  EXPECT_FLOAT_EQ(pts[1].x, 0.001F);
  EXPECT_FLOAT_EQ(pts[1].y, -0.002F);
  EXPECT_FLOAT_EQ(pts[1].z, 0.003F);
  EXPECT_EQ(pts[1].reflectivity, 7);
  EXPECT_EQ(pts[1].tag, 0x05);
  EXPECT_EQ(pts[1].line, 2);
  EXPECT_EQ(pts[1].index, 2);
  EXPECT_EQ(pts[1].stamp_ns, static_cast<StampNs>(stamp) + 10'000);
}

TEST(LivoxHeader, RecordTimesRoundToTheNearestNanosecond) {
  PacketHeader h;
  h.timestamp_ns = 1000;
  h.time_interval_0p1us = 1;  // 100 ns over 3 points: 33.3 ns apart
  h.dot_num = 3;
  EXPECT_EQ(record_time_ns(h, 0), 1000);
  EXPECT_EQ(record_time_ns(h, 1), 1033);
  EXPECT_EQ(record_time_ns(h, 2), 1067);
  h.time_interval_0p1us = 4800;  // Mid-360: 96 points over 480 us
  h.dot_num = 96;
  EXPECT_EQ(record_time_ns(h, 95), 1000 + 95 * 5000);
}

TEST(LivoxFormats, CartesianLowSphericalAndDualEcho) {
  Packet low = make_header(0x02, 2, 8, 100, 1, 5'000'000);
  put_i16(low, 36, -150);  // -1.50 m
  put_i16(low, 38, 32767);
  put_i16(low, 40, 1);
  low[42] = 99;
  low[43] = 0x20;
  reseal(low);
  std::vector<Point> pts;
  DecodeCounts counts;
  DecoderConfig config;
  config.crc = CrcPolicy::kEnforce;
  ASSERT_EQ(decode_points(low, config, pts, nullptr, &counts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 1U);
  EXPECT_EQ(counts.zero_points, 1U);
  EXPECT_FLOAT_EQ(pts[0].x, -1.5F);
  EXPECT_FLOAT_EQ(pts[0].y, 327.67F);
  EXPECT_FLOAT_EQ(pts[0].z, 0.01F);
  EXPECT_EQ(pts[0].reflectivity, 99);
  EXPECT_EQ(pts[0].tag, 0x20);

  // Spherical: zenith 90 deg / azimuth 90 deg -> +y; zenith 0 -> +z; zenith 90 / azimuth 180 -> -x.
  Packet sph = make_header(0x03, 4, 10, 400, 2, 7'000'000);
  auto put_sph = [&](std::size_t i, std::uint32_t depth_mm, std::uint16_t theta,
                     std::uint16_t phi) {
    put_u32(sph, 36 + 10 * i, depth_mm);
    put_u16(sph, 40 + 10 * i, theta);
    put_u16(sph, 42 + 10 * i, phi);
    sph[44 + 10 * i] = static_cast<std::uint8_t>(10 + i);
  };
  put_sph(0, 10'000, 9000, 9000);
  put_sph(1, 2'500, 0, 12345);
  put_sph(2, 0, 9000, 0);  // depth 0: no return
  put_sph(3, 4'000, 9000, 18000);
  reseal(sph);
  pts.clear();
  ASSERT_EQ(decode_points(sph, config, pts, nullptr, &counts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 3U);
  EXPECT_EQ(counts.zero_points, 1U);
  EXPECT_NEAR(pts[0].x, 0.0, 1e-6);
  EXPECT_NEAR(pts[0].y, 10.0, 1e-5);
  EXPECT_NEAR(pts[0].z, 0.0, 1e-6);
  EXPECT_NEAR(pts[1].x, 0.0, 1e-6);
  EXPECT_NEAR(pts[1].y, 0.0, 1e-6);
  EXPECT_NEAR(pts[1].z, 2.5, 1e-6);
  EXPECT_NEAR(pts[2].x, -4.0, 1e-6);
  EXPECT_NEAR(pts[2].y, 0.0, 1e-6);
  EXPECT_EQ(pts[2].index, 3);
  EXPECT_EQ(pts[2].reflectivity, 13);
  EXPECT_EQ(pts[2].stamp_ns, 7'000'000 + 3 * 10'000);

  // Dual echo: two high-resolution returns per record, the second one empty here.
  Packet dual = make_header(0x11, 1, 28, 50, 3, 9'000'000);
  put_i32(dual, 36, 1000);
  put_i32(dual, 40, 2000);
  put_i32(dual, 44, 3000);
  dual[48] = 50;
  reseal(dual);
  pts.clear();
  ASSERT_EQ(decode_points(dual, config, pts, nullptr, &counts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 1U);
  EXPECT_EQ(counts.zero_points, 1U);
  EXPECT_FLOAT_EQ(pts[0].z, 3.0F);
  EXPECT_EQ(pts[0].echo, 0);
  put_i32(dual, 50, -7);
  dual[62] = 51;
  reseal(dual);
  pts.clear();
  ASSERT_EQ(decode_points(dual, config, pts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 2U);
  EXPECT_FLOAT_EQ(pts[1].x, -0.007F);
  EXPECT_EQ(pts[1].echo, 1);
  EXPECT_EQ(pts[1].reflectivity, 51);
  EXPECT_EQ(pts[1].stamp_ns, pts[0].stamp_ns);
}

TEST(LivoxFormats, FastLioTagFilterDropsOtherReturnNumbers) {
  Packet p = make_header(0x01, 4, 14, 200, 0, 1000);
  const std::uint8_t tags[4] = {0x00, 0x10, 0x20, 0x35};
  for (std::size_t i = 0; i < 4; ++i) {
    put_i32(p, 36 + 14 * i, 1000);
    p[36 + 14 * i + 13] = tags[i];
  }
  reseal(p);
  DecoderConfig config;
  std::vector<Point> pts;
  ASSERT_EQ(decode_points(p, config, pts), PacketStatus::kOk);
  EXPECT_EQ(pts.size(), 4U);
  config.fast_lio_tag_filter = true;
  pts.clear();
  DecodeCounts counts;
  ASSERT_EQ(decode_points(p, config, pts, nullptr, &counts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 2U);
  EXPECT_EQ(counts.tag_rejected, 2U);
  EXPECT_EQ(pts[0].tag, 0x00);
  EXPECT_EQ(pts[1].tag, 0x10);
}

TEST(LivoxImu, HandBuiltRecordInGBecomesMetresPerSecondSquared) {
  Packet p = make_header(0x00, 1, 24, 0, 77, 1'234'567'890);
  const float v[6] = {0.01F, -0.02F, 0.03F, 0.1F, -0.2F, 1.0F};
  for (std::size_t i = 0; i < 6; ++i) put_f32(p, 36 + 4 * i, v[i]);
  reseal(p);
  DecoderConfig config;
  config.crc = CrcPolicy::kEnforce;
  ImuSample s;
  PacketHeader h;
  ASSERT_EQ(decode_imu(p, config, s, &h), PacketStatus::kOk);
  EXPECT_EQ(s.stamp_ns, 1'234'567'890);
  EXPECT_EQ(h.udp_cnt, 77);
  EXPECT_DOUBLE_EQ(s.gyro_radps.x(), static_cast<double>(0.01F));
  EXPECT_DOUBLE_EQ(s.gyro_radps.y(), static_cast<double>(-0.02F));
  EXPECT_DOUBLE_EQ(s.gyro_radps.z(), static_cast<double>(0.03F));
  EXPECT_DOUBLE_EQ(s.accel_mps2.x(), static_cast<double>(0.1F) * 9.80665);
  EXPECT_DOUBLE_EQ(s.accel_mps2.y(), static_cast<double>(-0.2F) * 9.80665);
  EXPECT_DOUBLE_EQ(s.accel_mps2.z(), 9.80665);
  EXPECT_FALSE(s.saturated);

  // An IMU packet is not a point packet, and the reverse.
  std::vector<Point> pts;
  EXPECT_EQ(decode_points(p, config, pts), PacketStatus::kWrongDataType);
  Packet points = make_header(0x01, 1, 14, 10, 0, 5);
  reseal(points);
  EXPECT_EQ(decode_imu(points, config, s), PacketStatus::kWrongDataType);
  // A CRC mismatch: reported under kCount, rejected under kEnforce.
  Packet flipped = p;
  flipped[40] ^= 0x04;
  bool mismatch = false;
  DecoderConfig count;
  count.crc = CrcPolicy::kCount;
  EXPECT_EQ(decode_imu(flipped, count, s, nullptr, &mismatch), PacketStatus::kOk);
  EXPECT_TRUE(mismatch);
  EXPECT_EQ(decode_imu(flipped, config, s, nullptr, &mismatch), PacketStatus::kBadCrc);
  EXPECT_EQ(decode_imu(p, count, s, nullptr, &mismatch), PacketStatus::kOk);
  EXPECT_FALSE(mismatch);
  // NaN is refused.
  put_f32(p, 36, std::numeric_limits<float>::quiet_NaN());
  reseal(p);
  EXPECT_EQ(decode_imu(p, config, s), PacketStatus::kNonFinite);
}

TEST(LivoxImu, EncodeDecodeRoundTrip) {
  ImuSample in;
  in.stamp_ns = 1'700'000'000'000'000'123LL;
  in.gyro_radps = {0.5, -1.25, 3.0};
  in.accel_mps2 = {0.3, -9.7, 19.6};
  std::array<std::uint8_t, 64> buf{};
  const std::size_t n = encode_imu_packet(in, 4242, TimeType::kGps, buf);
  ASSERT_EQ(n, 60U);
  Packet p(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  EXPECT_EQ(get_u16(p, 1), 60);
  EXPECT_EQ(get_u16(p, 5), 1);
  EXPECT_EQ(get_u16(p, 7), 4242);
  EXPECT_EQ(p[10], 0x00);
  EXPECT_EQ(p[11], 0x02);
  EXPECT_EQ(get_u64(p, 28), static_cast<std::uint64_t>(in.stamp_ns));
  DecoderConfig config;
  config.crc = CrcPolicy::kEnforce;
  ImuSample out;
  ASSERT_EQ(decode_imu(p, config, out), PacketStatus::kOk);
  EXPECT_EQ(out.stamp_ns, in.stamp_ns);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(out.gyro_radps[i], in.gyro_radps[i], 1e-6 * std::abs(in.gyro_radps[i]));
    EXPECT_NEAR(out.accel_mps2[i], in.accel_mps2[i], 1e-6 * std::abs(in.accel_mps2[i]) + 1e-9);
  }
  std::array<std::uint8_t, 40> small{};
  EXPECT_EQ(encode_imu_packet(in, 0, TimeType::kPtp, small), 0U);
}

TEST(LivoxStatus, MalformedPacketsAreRejectedWithTheirReason) {
  DecoderConfig enforce;
  enforce.crc = CrcPolicy::kEnforce;
  std::vector<Point> pts;
  Packet good = make_header(0x01, 2, 14, 100, 0, 1000);
  put_i32(good, 36, 5);
  reseal(good);
  ASSERT_EQ(decode_points(good, enforce, pts), PacketStatus::kOk);
  pts.clear();

  Packet shorter(good.begin(), good.end() - 1);
  EXPECT_EQ(decode_points(shorter, enforce, pts), PacketStatus::kTooShort);
  EXPECT_EQ(decode_points(Bytes(good).first(35), enforce, pts), PacketStatus::kTooShort);
  Packet bad_len = good;
  put_u16(bad_len, 1, 30);
  EXPECT_EQ(decode_points(bad_len, enforce, pts), PacketStatus::kBadLength);
  Packet bad_dots = good;
  put_u16(bad_dots, 5, 3);
  EXPECT_EQ(decode_points(bad_dots, enforce, pts), PacketStatus::kBadLength);
  Packet bad_type = good;
  bad_type[10] = 0x07;
  EXPECT_EQ(decode_points(bad_type, enforce, pts), PacketStatus::kUnknownDataType);
  Packet bad_crc = good;
  bad_crc[40] ^= 0x01;
  EXPECT_EQ(decode_points(bad_crc, enforce, pts), PacketStatus::kBadCrc);
  DecoderConfig count;
  count.crc = CrcPolicy::kCount;
  DecodeCounts counts;
  EXPECT_EQ(decode_points(bad_crc, count, pts, nullptr, &counts), PacketStatus::kOk);
  EXPECT_TRUE(counts.crc_mismatch);
  pts.clear();
  Packet no_interval = good;
  put_u16(no_interval, 3, 0);
  reseal(no_interval);
  EXPECT_EQ(decode_points(no_interval, enforce, pts), PacketStatus::kBadTimeInterval);
  // A point-spacing bound: 100 x 0.1 us over 2 points = 5 us apart.
  DecoderConfig bounded = enforce;
  bounded.max_point_period_ns = 5000;
  EXPECT_EQ(decode_points(good, bounded, pts), PacketStatus::kOk);
  pts.clear();
  bounded.max_point_period_ns = 4999;
  EXPECT_EQ(decode_points(good, bounded, pts), PacketStatus::kBadTimeInterval);
  Packet huge_stamp = good;
  put_u64(huge_stamp, 28, 0x8000'0000'0000'0000ULL);
  reseal(huge_stamp);
  EXPECT_EQ(decode_points(huge_stamp, enforce, pts), PacketStatus::kBadTimestamp);
  EXPECT_TRUE(pts.empty());
  // Trailing bytes after `length` are ignored.
  Packet longer = good;
  longer.push_back(0xAB);
  EXPECT_EQ(decode_points(longer, enforce, pts), PacketStatus::kOk);
  EXPECT_EQ(to_string(PacketStatus::kBadCrc), "bad crc32");
}

/// Encodes a synthetic stream: one point in every slot from t0 for `count` points, x = index
/// [mm]; returns the packets.
std::vector<Packet> synthetic_stream(StampNs t0, std::int64_t count) {
  std::vector<Packet> packets;
  PointEncoderConfig config;
  config.has_grid_origin = true;
  config.grid_origin_ns = t0;
  auto enc = PointEncoder::create(
      config, [&](Bytes b, StampNs) { packets.emplace_back(b.begin(), b.end()); });
  EXPECT_TRUE(enc.has_value());
  for (std::int64_t n = 0; n < count; ++n) {
    LidarPoint p;
    p.x = static_cast<float>(n % 30000 + 1) * 0.001F;
    p.y = 1.0F;
    p.intensity = 10.0F;
    enc->push(p, t0 + n * kMid360PointPeriodNs);
  }
  enc->flush();
  return packets;
}

struct Collected {
  std::vector<LidarScan> scans;
  std::vector<SweepInfo> infos;
};

Collected run(ScanAssembler& a, const std::vector<Packet>& packets) {
  Collected c;
  for (const Packet& p : packets) {
    const bool waiting = a.push(p, 0).sweep_ready;
    EXPECT_EQ(waiting, a.has_sweep());
    while (a.has_sweep()) {
      c.scans.emplace_back();
      c.infos.emplace_back();
      a.take_sweep(c.scans.back(), &c.infos.back());
    }
  }
  LidarScan s;
  SweepInfo info;
  if (a.flush(s, &info)) {
    c.scans.push_back(std::move(s));
    c.infos.push_back(info);
  }
  EXPECT_FALSE(a.has_sweep());
  EXPECT_EQ(a.stats().sweeps_overwritten, 0U);
  return c;
}

TEST(LivoxAssembler, CutsSweepsAtWindowsOfTheSensorClock) {
  // Start 30 ms into a window of phase 7 ms; 0.25 s of points = 50 000 points.
  const std::int64_t phase = 7'000'000;
  const StampNs window0 = 1'700'000'000'000'000'000LL + phase;
  const StampNs t0 = window0 + 30'000'000;
  const std::int64_t count = 50'000;
  const std::vector<Packet> packets = synthetic_stream(t0, count);
  ScanAssemblerConfig config;
  config.frame_phase_ns = phase;
  config.decoder.crc = CrcPolicy::kEnforce;
  ScanAssembler a(config);
  const Collected c = run(a, packets);
  // Windows [w0, w0 + 100 ms): the last 70 ms (14 000 points, partial); the next one full
  // (20 000); the third the first 80 ms (16 000, partial).
  ASSERT_EQ(c.scans.size(), 3U);
  EXPECT_EQ(a.stats().sweeps, 3U);
  EXPECT_EQ(a.stats().lost, 0U);
  EXPECT_EQ(a.stats().malformed, 0U);
  EXPECT_EQ(a.stats().bad_crc, 0U);
  EXPECT_EQ(a.stats().points, static_cast<std::uint64_t>(count));
  std::size_t total = 0;
  for (std::size_t k = 0; k < c.scans.size(); ++k) {
    const LidarScan& s = c.scans[k];
    const SweepInfo& info = c.infos[k];
    EXPECT_EQ(s.start_ns, window0 + static_cast<StampNs>(k) * 100'000'000) << k;
    EXPECT_EQ(info.window, (window0 - phase) / 100'000'000 + static_cast<std::int64_t>(k));
    EXPECT_EQ(info.window_start_ns, s.start_ns);
    EXPECT_EQ(info.window_end_ns, s.start_ns + 100'000'000);
    EXPECT_EQ(s.end_ns, info.last_record_ns);
    for (const LidarPoint& p : s.points) {
      ASSERT_LT(p.offset_ns, 100'000'000U);
      // x encodes the point's index n, so its time is known: t0 + n * 5 us.
      const auto n = static_cast<std::int64_t>(std::lround(p.x * 1000.0F)) - 1;
      const StampNs t = s.start_ns + p.offset_ns;
      ASSERT_EQ((t - t0) % 5000, 0);
      ASSERT_EQ(((t - t0) / 5000) % 30000, n);
    }
    total += s.points.size();
  }
  EXPECT_EQ(total, static_cast<std::size_t>(count));
  EXPECT_TRUE(c.infos[0].partial);
  EXPECT_EQ(c.scans[0].points.size(), 14'000U);
  EXPECT_EQ(c.infos[0].first_record_ns, t0);
  EXPECT_FALSE(c.infos[1].partial);
  EXPECT_EQ(c.scans[1].points.size(), 20'000U);
  EXPECT_EQ(c.infos[1].first_record_ns, c.scans[1].start_ns);
  EXPECT_EQ(c.infos[1].last_record_ns, c.scans[1].start_ns + 100'000'000 - 5000);
  // Window 1 starts at record 80 of packet 145 (70 ms = 145.83 packets after t0): 16 records
  // of it, 208 full packets, 16 records of the next.
  EXPECT_EQ(c.infos[1].packets, 210U);
  EXPECT_TRUE(c.infos[2].partial);
  EXPECT_EQ(c.scans[2].points.size(), 16'000U);
  EXPECT_EQ(c.infos[2].time_type, static_cast<std::uint8_t>(TimeType::kPtp));
  EXPECT_EQ(a.stats().partial_sweeps, 2U);
}

/// Rewrites a packet's timestamp / udp_cnt and reseals it.
void set_stamp(Packet& p, std::uint64_t stamp) {
  put_u64(p, 28, stamp);
  reseal(p);
}

TEST(LivoxAssembler, CountsLossDuplicatesReorderingAndTimeJumps) {
  const StampNs t0 = 1'000'000'000'000LL;                         // window-aligned (phase 0)
  std::vector<Packet> packets = synthetic_stream(t0, 96 * 1000);  // 1000 packets, 0.48 s
  ASSERT_EQ(packets.size(), 1000U);
  std::vector<Packet> stream;
  for (std::size_t i = 0; i < packets.size(); ++i) {
    if (i >= 100 && i < 103) continue;  // 3 lost inside window 0 (packets 100..102 ~ 48 ms)
    stream.push_back(packets[i]);
    if (i == 300) stream.push_back(packets[i]);  // duplicate
  }
  // Swap two packets: one reordered (dropped) and, seen first, one counted lost.
  const auto swap_at = static_cast<std::ptrdiff_t>(500 - 3 + 1);
  std::iter_swap(stream.begin() + swap_at, stream.begin() + swap_at + 1);
  ScanAssemblerConfig config;
  config.decoder.crc = CrcPolicy::kEnforce;
  ScanAssembler a(config);
  const Collected c = run(a, stream);
  EXPECT_EQ(a.stats().duplicates, 1U);
  EXPECT_EQ(a.stats().reordered, 1U);
  EXPECT_EQ(a.stats().lost, 4U);
  EXPECT_EQ(a.stats().time_jumps, 0U);
  EXPECT_EQ(a.stats().packets, 1000U - 3U - 1U);
  ASSERT_EQ(c.scans.size(), 5U);
  EXPECT_TRUE(c.infos[0].partial);
  EXPECT_EQ(c.infos[0].lost_packets, 3U);
  EXPECT_EQ(c.scans[0].points.size(), 20'000U - 3U * 96U);
  EXPECT_FALSE(c.infos[1].partial);
  EXPECT_EQ(c.infos[1].lost_packets, 0U);
  // Packet 499 (in window 2: 0.2395 s) was lost-then-late.
  EXPECT_TRUE(c.infos[2].partial);
  EXPECT_EQ(c.infos[2].lost_packets, 1U);
  EXPECT_FALSE(c.infos[3].partial);

  // A time jump of +10 s from packet 300 on (144 ms, inside window 1) restarts the stream: no
  // loss counted, the sweep in progress emitted as partial.
  std::vector<Packet> jumped = packets;
  for (std::size_t i = 300; i < jumped.size(); ++i) {
    set_stamp(jumped[i], get_u64(jumped[i], 28) + 10'000'000'000ULL);
  }
  ScanAssembler b(config);
  const Collected cj = run(b, jumped);
  EXPECT_EQ(b.stats().time_jumps, 1U);
  EXPECT_EQ(b.stats().lost, 0U);
  EXPECT_EQ(b.stats().reordered, 0U);
  ASSERT_GE(cj.scans.size(), 3U);
  EXPECT_FALSE(cj.infos[0].partial);
  EXPECT_TRUE(cj.infos[1].partial);  // window 1 cut at packet 300 (144 ms)
  EXPECT_EQ(cj.scans[1].points.size(), 300U * 96U - 20'000U);
  EXPECT_TRUE(cj.infos[2].partial);  // starts 44 ms into its window
  EXPECT_EQ(cj.scans[2].start_ns, t0 + 10'000'000'000LL + 100'000'000LL);

  // A udp_cnt reset to 0 with a continuous timestamp is a counter reset, not loss.
  std::vector<Packet> reset = packets;
  for (std::size_t i = 400; i < reset.size(); ++i) {
    put_u16(reset[i], 7, static_cast<std::uint16_t>(i - 400));
    reseal(reset[i]);
  }
  ScanAssembler r(config);
  run(r, reset);
  EXPECT_EQ(r.stats().counter_resets, 1U);
  EXPECT_EQ(r.stats().lost, 0U);
  EXPECT_EQ(r.stats().partial_sweeps, 1U);  // only the last, truncated one
}

TEST(LivoxAssembler, PushSaysWhatBecameOfEachPacket) {
  const std::vector<Packet> packets = synthetic_stream(1'000'000'000'000LL, 96 * 4);
  ASSERT_EQ(packets.size(), 4U);
  ScanAssemblerConfig config;
  config.decoder.crc = CrcPolicy::kEnforce;
  ScanAssembler a(config);
  using liod::drivers::PacketVerdict;
  EXPECT_EQ(a.push(packets[0], 0).verdict, PacketVerdict::kAccepted);
  EXPECT_EQ(a.push(packets[0], 0).verdict, PacketVerdict::kDuplicate);
  EXPECT_EQ(a.push(packets[2], 0).verdict, PacketVerdict::kAccepted);
  EXPECT_EQ(a.push(packets[1], 0).verdict, PacketVerdict::kReordered);
  Packet bad_crc = packets[3];
  bad_crc[40] ^= 0x01;
  const ScanAssembler::Status crc = a.push(bad_crc, 0);
  EXPECT_EQ(crc.verdict, PacketVerdict::kMalformed);
  EXPECT_EQ(crc.packet, PacketStatus::kBadCrc);
  const ScanAssembler::Status cut = a.push(Bytes(packets[3]).first(35), 0);
  EXPECT_EQ(cut.verdict, PacketVerdict::kMalformed);
  EXPECT_EQ(cut.packet, PacketStatus::kTooShort);
  // An enforced CRC mismatch counts in bad_crc, not in malformed.
  EXPECT_EQ(a.stats().bad_crc, 1U);
  EXPECT_EQ(a.stats().malformed, 1U);
  EXPECT_EQ(a.stats().duplicates, 1U);
  EXPECT_EQ(a.stats().reordered, 1U);
  EXPECT_EQ(a.stats().packets, 2U);
}

TEST(LivoxAssembler, OverlappingPacketNeverReachesBackIntoAnEmittedWindow) {
  // Packet A starts 1 ms before the end of window 0 and spans 6 ms (time_interval 60000), so its
  // last records open window 1. Packet B starts 0.5 ms after A: its first records lie in window
  // 0, which is already emitted; they are dropped and counted, the rest go to window 1.
  const StampNs w1 = 2'000'000'000LL;
  auto make = [](StampNs stamp, std::uint16_t udp_cnt, std::uint16_t interval) {
    Packet p = make_header(0x01, 6, 14, interval, udp_cnt, static_cast<std::uint64_t>(stamp));
    for (std::size_t i = 0; i < 6; ++i) put_i32(p, 36 + 14 * i, 1000);
    reseal(p);
    return p;
  };
  const Packet a = make(w1 - 1'000'000, 0, 60'000);  // records 1 ms apart: 1 in w0, 5 in w1
  const Packet b = make(w1 - 500'000, 1, 600);       // records 10 us apart: all 6 in w0
  const Packet c = make(w1 + 200'000, 2, 600);       // all in w1
  ScanAssembler assembler;
  EXPECT_TRUE(assembler.push(a, 0));  // window 0 completed by A's own records
  LidarScan s;
  SweepInfo info;
  assembler.take_sweep(s, &info);
  EXPECT_EQ(s.points.size(), 1U);  // w0 had only A's record 0 (w1 - 1 ms); record 1 is at w1
  EXPECT_FALSE(assembler.push(b, 0));
  EXPECT_EQ(assembler.stats().out_of_window, 6U);
  EXPECT_FALSE(assembler.push(c, 0));
  ASSERT_TRUE(assembler.flush(s, &info));
  EXPECT_EQ(s.start_ns, w1);
  EXPECT_EQ(s.points.size(), 5U + 6U);
  for (const LidarPoint& p : s.points) EXPECT_LT(p.offset_ns, 100'000'000U);
}

TEST(LivoxAssembler, TimeJumpRightBeforeABoundaryCompletesTwoSweepsInOnePush) {
  const StampNs t0 = 3'000'000'000LL;
  std::vector<Packet> packets = synthetic_stream(t0, 96 * 200);
  // From packet 50 (24 ms) on, +10 s and placed so that packet 50 starts 100 us before a window
  // boundary: its first 20 records close that window, the rest open the next.
  const StampNs boundary = t0 + 10'000'000'000LL + 100'000'000LL;
  const std::uint64_t shift =
      static_cast<std::uint64_t>(boundary - 100'000) - get_u64(packets[50], 28);
  for (std::size_t i = 50; i < packets.size(); ++i) {
    put_u64(packets[i], 28, get_u64(packets[i], 28) + shift);
    reseal(packets[i]);
  }
  ScanAssembler a;
  for (std::size_t i = 0; i < 50; ++i) EXPECT_FALSE(a.push(packets[i], 0));
  ASSERT_TRUE(a.push(packets[50], 0));
  LidarScan s;
  SweepInfo info;
  ASSERT_TRUE(a.has_sweep());
  a.take_sweep(s, &info);
  EXPECT_EQ(s.start_ns, t0);  // cut by the jump: 50 packets of window 0
  EXPECT_EQ(s.points.size(), 50U * 96U);
  EXPECT_TRUE(info.partial);
  ASSERT_TRUE(a.has_sweep());
  a.take_sweep(s, &info);
  EXPECT_EQ(s.start_ns, boundary - 100'000'000LL);
  EXPECT_EQ(s.points.size(), 20U);
  EXPECT_TRUE(info.partial);
  EXPECT_FALSE(a.has_sweep());
  a.take_sweep(s, &info);  // nothing waiting: empty
  EXPECT_TRUE(s.points.empty());
  EXPECT_EQ(a.stats().time_jumps, 1U);
  EXPECT_EQ(a.stats().sweeps_overwritten, 0U);

  // A caller taking one sweep per true return gets the second at the next packet.
  ScanAssembler b;
  std::vector<StampNs> starts;
  for (const Packet& p : packets) {
    if (b.push(p, 0)) {
      b.take_sweep(s);
      starts.push_back(s.start_ns);
    }
  }
  ASSERT_GE(starts.size(), 2U);
  EXPECT_EQ(starts[0], t0);
  EXPECT_EQ(starts[1], boundary - 100'000'000LL);
  EXPECT_FALSE(b.has_sweep());
  EXPECT_EQ(b.stats().sweeps_overwritten, 0U);
}

TEST(LivoxAssembler, UdpCounterWrapsWithoutLoss) {
  const StampNs t0 = 5'000'000'000LL;
  std::vector<Packet> packets = synthetic_stream(t0, 96 * 40);
  for (std::size_t i = 0; i < packets.size(); ++i) {
    put_u16(packets[i], 7, static_cast<std::uint16_t>(65530 + i));  // wraps after 6 packets
    reseal(packets[i]);
  }
  ScanAssembler a;
  run(a, packets);
  EXPECT_EQ(a.stats().lost, 0U);
  EXPECT_EQ(a.stats().counter_resets, 0U);
  EXPECT_EQ(a.stats().packets, 40U);
}

TEST(LivoxEncoder, SlotsZeroFillRetimingAndErrors) {
  std::vector<Packet> packets;
  std::vector<StampNs> firsts;
  PointEncoderConfig config;
  config.points_per_packet = 4;
  config.point_period_ns = 1000;  // time_interval 40 x 0.1 us
  auto enc = PointEncoder::create(config, [&](Bytes b, StampNs t) {
    packets.emplace_back(b.begin(), b.end());
    firsts.push_back(t);
  });
  ASSERT_TRUE(enc.has_value()) << enc.error();
  LidarPoint p;
  p.x = 1.0F;
  enc->push(p, 10'000);  // origin, slot 0
  enc->push(p, 12'000);  // slot 2 (slot 1 zero)
  enc->push(p, 12'000);  // same time: retimed into slot 3
  enc->push(p, 21'000);  // slot 11: packet 1 is all zero, packet 2 slot 3
  enc->flush();
  ASSERT_EQ(packets.size(), 3U);
  EXPECT_EQ(firsts[0], 10'000);
  EXPECT_EQ(firsts[1], 14'000);
  EXPECT_EQ(firsts[2], 18'000);
  EXPECT_EQ(enc->stats().retimed, 1U);
  EXPECT_EQ(enc->stats().max_retime_ns, 1000);
  EXPECT_EQ(enc->stats().zero_records, 12U - 4U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(get_u16(packets[i], 3), 40);
    EXPECT_EQ(get_u16(packets[i], 5), 4);
    EXPECT_EQ(get_u16(packets[i], 7), i);
  }
  DecoderConfig dc;
  dc.crc = CrcPolicy::kEnforce;
  std::vector<Point> pts;
  DecodeCounts counts;
  ASSERT_EQ(decode_points(packets[0], dc, pts, nullptr, &counts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 3U);
  EXPECT_EQ(counts.zero_points, 1U);
  EXPECT_EQ(pts[1].stamp_ns, 12'000);
  EXPECT_EQ(pts[2].stamp_ns, 13'000);
  pts.clear();
  ASSERT_EQ(decode_points(packets[1], dc, pts, nullptr, &counts), PacketStatus::kOk);
  EXPECT_TRUE(pts.empty());
  EXPECT_EQ(counts.zero_points, 4U);
  pts.clear();
  ASSERT_EQ(decode_points(packets[2], dc, pts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 1U);
  EXPECT_EQ(pts[0].stamp_ns, 21'000);

  // A gap beyond max_fill_ns restarts the grid at the next point.
  packets.clear();
  firsts.clear();
  config.max_fill_ns = 100'000;
  auto gap = PointEncoder::create(config, [&](Bytes b, StampNs t) {
    packets.emplace_back(b.begin(), b.end());
    firsts.push_back(t);
  });
  ASSERT_TRUE(gap.has_value());
  gap->push(p, 0);
  gap->push(p, 1'000'500);
  gap->flush();
  ASSERT_EQ(packets.size(), 2U);
  EXPECT_EQ(firsts[1], 1'000'500);
  EXPECT_EQ(gap->stats().grid_restarts, 1U);

  // Out-of-range coordinates are clamped and counted; cm rounding in the low format.
  config.data_type = DataType::kCartesianLow;
  packets.clear();
  auto low = PointEncoder::create(
      config, [&](Bytes b, StampNs) { packets.emplace_back(b.begin(), b.end()); });
  ASSERT_TRUE(low.has_value());
  LidarPoint far;
  far.x = 1000.0F;  // > 327.67 m
  far.y = -0.126F;
  far.z = 0.004F;
  low->push(far, 0);
  low->flush();
  EXPECT_EQ(low->stats().clamped, 1U);
  pts.clear();
  ASSERT_EQ(decode_points(packets.at(0), dc, pts), PacketStatus::kOk);
  ASSERT_EQ(pts.size(), 1U);
  EXPECT_FLOAT_EQ(pts[0].x, 327.67F);
  EXPECT_FLOAT_EQ(pts[0].y, -0.13F);
  EXPECT_FLOAT_EQ(pts[0].z, 0.0F);

  config.data_type = DataType::kSpherical;
  EXPECT_FALSE(PointEncoder::create(config, nullptr).has_value());
  config.data_type = DataType::kCartesianHigh;
  config.point_period_ns = 333;
  const auto bad = PointEncoder::create(config, nullptr);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().find("point_period_ns 333"), std::string::npos) << bad.error();
}

/// A short simulated Mid-360 sequence.
sim::Simulation make_mid360() {
  sim::SimulationConfig c;
  c.seed = 7;
  c.scene = sim::SceneKind::kStreet;
  c.motion.kind = sim::MotionKind::kDrive;
  c.motion.duration_s = 1.0;
  c.rest_s = 0.0;
  c.lidar = "Mid-360";
  auto s = sim::Simulation::create(c);
  EXPECT_TRUE(s.has_value()) << (s ? "" : s.error());
  return std::move(*s);
}

TEST(LivoxRoundTrip, SimulatedMid360SweepsSurviveEncodeDecode) {
  const sim::Simulation s = make_mid360();
  const sim::ScanSimulator& lidar = s.lidar();
  ASSERT_EQ(lidar.config().model.name, "Mid-360");
  const std::size_t sweeps = std::min<std::size_t>(3, lidar.num_sweeps());
  ASSERT_GE(sweeps, 2U);
  const StampNs first = lidar.sweep_start_ns(0);

  std::vector<Packet> packets;
  PointEncoderConfig ec;
  ec.has_grid_origin = true;
  ec.grid_origin_ns = first;
  ec.frame_phase_ns = first % 100'000'000;
  auto enc =
      PointEncoder::create(ec, [&](Bytes b, StampNs) { packets.emplace_back(b.begin(), b.end()); });
  ASSERT_TRUE(enc.has_value());
  std::vector<LidarScan> truth;
  for (std::size_t k = 0; k < sweeps; ++k) {
    truth.push_back(lidar.sweep(k));
    enc->push_scan(truth.back());
  }
  enc->flush();
  EXPECT_EQ(enc->stats().retimed, 0U);
  EXPECT_EQ(enc->stats().max_retime_ns, 0);
  EXPECT_EQ(enc->stats().clamped, 0U);
  for (const Packet& p : packets) ASSERT_EQ(p.size(), 36U + 96U * 14U);

  ScanAssemblerConfig ac;
  ac.frame_phase_ns = first % 100'000'000;
  ac.decoder.crc = CrcPolicy::kEnforce;
  ScanAssembler a(ac);
  const Collected c = run(a, packets);
  EXPECT_EQ(a.stats().malformed, 0U);
  EXPECT_EQ(a.stats().bad_crc, 0U);
  EXPECT_EQ(a.stats().lost, 0U);
  ASSERT_GE(c.scans.size(), sweeps);
  for (std::size_t k = 0; k < sweeps; ++k) {
    const LidarScan& want = truth[k];
    const LidarScan& got = c.scans[k];
    EXPECT_FALSE(c.infos[k].partial) << k;
    EXPECT_EQ(got.start_ns, lidar.sweep_start_ns(k));
    ASSERT_EQ(got.points.size(), want.points.size()) << k;
    ASSERT_GT(got.points.size(), 1000U);
    const StampNs shift = want.start_ns - got.start_ns;
    for (std::size_t i = 0; i < got.points.size(); ++i) {
      const LidarPoint& g = got.points[i];
      const LidarPoint& w = want.points[i];
      // Cartesian high: 1 mm units, so within half a millimetre (plus float rounding).
      ASSERT_NEAR(g.x, w.x, 0.5e-3 + 4e-6) << k << " " << i;
      ASSERT_NEAR(g.y, w.y, 0.5e-3 + 4e-6);
      ASSERT_NEAR(g.z, w.z, 0.5e-3 + 4e-6);
      ASSERT_EQ(g.intensity, w.intensity);
      ASSERT_EQ(static_cast<StampNs>(g.offset_ns), static_cast<StampNs>(w.offset_ns) + shift);
      ASSERT_EQ(g.ring, w.ring);
    }
  }
  // The points after the last simulated sweep are only the zero records of the last packet.
  for (std::size_t k = sweeps; k < c.scans.size(); ++k) EXPECT_TRUE(c.scans[k].points.empty());
}

TEST(LivoxRoundTrip, SimulatedImuStreamSurvivesEncodeDecode) {
  const sim::Simulation s = make_mid360();
  const std::vector<ImuSample>& samples = s.imu().samples;
  ASSERT_GT(samples.size(), 150U);
  DecoderConfig config;
  config.crc = CrcPolicy::kEnforce;
  std::array<std::uint8_t, 60> buf{};
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const ImuSample& in = samples[i];
    ASSERT_EQ(encode_imu_packet(in, static_cast<std::uint16_t>(i), TimeType::kPtp, buf), 60U);
    ImuSample out;
    PacketHeader h;
    ASSERT_EQ(decode_imu(buf, config, out, &h), PacketStatus::kOk);
    EXPECT_EQ(h.udp_cnt, static_cast<std::uint16_t>(i));
    ASSERT_EQ(out.stamp_ns, in.stamp_ns);
    for (int k = 0; k < 3; ++k) {
      // f32 on the wire: relative error below 2^-24 (plus the g round trip).
      ASSERT_NEAR(out.gyro_radps[k], in.gyro_radps[k], 1e-7 * std::abs(in.gyro_radps[k]) + 1e-12);
      ASSERT_NEAR(out.accel_mps2[k], in.accel_mps2[k], 1e-7 * std::abs(in.accel_mps2[k]) + 1e-12);
    }
  }
}

TEST(LivoxRobustness, TruncatedAndBitFlippedPacketsAreCountedNotCrashing) {
  const StampNs t0 = 1'700'000'000'000'000'000LL;
  const std::vector<Packet> packets = synthetic_stream(t0, 96 * 300);
  std::mt19937_64 rng(20261213);
  ScanAssemblerConfig config;
  config.decoder.crc = CrcPolicy::kEnforce;
  ScanAssembler a(config);
  std::vector<Point> pts;
  pts.reserve(256);
  std::size_t covered_flips = 0;
  std::size_t rejected_flips = 0;
  for (int round = 0; round < 3000; ++round) {
    Packet p = packets[rng() % packets.size()];
    const int kind = static_cast<int>(rng() % 3);
    if (kind == 0) {
      p.resize(rng() % (p.size() + 1));
    } else {
      const std::size_t flips = 1 + rng() % 4;
      const bool one_in_crc_range = flips == 1;
      std::size_t at = 0;
      for (std::size_t f = 0; f < flips; ++f) {
        at = rng() % p.size();
        p[at] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
      }
      if (one_in_crc_range && at >= 28) {
        ++covered_flips;
        pts.clear();
        if (decode_points(p, config.decoder, pts) != PacketStatus::kOk) ++rejected_flips;
      }
    }
    if (kind == 2) {
      // A random header on random data.
      for (std::size_t i = 0; i < std::min<std::size_t>(p.size(), 36); ++i) {
        p[i] = static_cast<std::uint8_t>(rng());
      }
    }
    pts.clear();
    const PacketStatus st = decode_points(p, config.decoder, pts);
    if (st == PacketStatus::kOk) {
      for (const Point& q : pts) ASSERT_TRUE(std::isfinite(q.x) && std::isfinite(q.z));
    }
    ImuSample imu;
    (void)decode_imu(p, config.decoder, imu);
    a.push(p, 0);
    if (round % 97 == 0) {
      LidarScan s;
      a.take_sweep(s);
    }
  }
  // CRC-32 catches every single-bit error in the bytes it covers.
  EXPECT_GT(covered_flips, 100U);
  EXPECT_EQ(rejected_flips, covered_flips);
  const StreamStats& st = a.stats();
  EXPECT_GT(st.malformed + st.bad_crc, 1000U);
  LidarScan s;
  a.flush(s);
  SUCCEED();
}

}  // namespace
}  // namespace liod::drivers::livox
