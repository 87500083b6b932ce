/// @file encoder.cpp
/// PandarXT32 data packet encoder (protocol 6.1, drivers/FORMATS.md §4.1), the inverse of the
/// decoder's XT32 path: header, 8 blocks of 32 units, tail with UTC date/time and UDP sequence.

#include <algorithm>
#include <cmath>
#include <cstring>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/hesai/hesai.hpp"
#include "time_fields.hpp"

namespace liod::drivers::hesai {
namespace {}  // namespace

bool encode_xt32_packet(const Xt32EncodePacket& packet, std::span<std::uint8_t> out) {
  const PacketLayout& l = layout(Model::kPandarXT32);
  constexpr int kAzimuthLimitCdeg = 36000;
  constexpr int kFirstYear = 2000, kLastYear = 2099, kYearBase = 1900;
  constexpr std::int64_t kNsPerUs = 1000, kUsPerSecond = 1'000'000;
  if (out.size() < kXt32PacketSize || packet.distance_unit_mm == 0 || packet.stamp_ns < 0) {
    return false;
  }
  for (const Xt32EncodeBlock& b : packet.blocks) {
    if (b.azimuth_cdeg >= kAzimuthLimitCdeg) return false;
  }
  const std::int64_t total_us = (packet.stamp_ns + kNsPerUs / 2) / kNsPerUs;
  detail::CivilTime civil;
  if (!detail::civil_from_seconds(total_us / kUsPerSecond, civil) || civil.year < kFirstYear ||
      civil.year > kLastYear) {
    return false;
  }

  std::uint8_t* p = out.data();
  std::memset(p, 0, kXt32PacketSize);
  // Header (12 bytes): 0xEEFF, protocol 6.1, laser/block counts, first-block return, unit,
  // returns, flags (bit 0: UDP sequence present).
  p[0] = 0xEE;
  p[1] = 0xFF;
  p[2] = 6;
  p[3] = 1;
  p[6] = static_cast<std::uint8_t>(l.channels);
  p[7] = static_cast<std::uint8_t>(l.blocks);
  const int returns = returns_of(static_cast<std::uint8_t>(packet.return_mode));
  p[8] = static_cast<std::uint8_t>(returns == 2 ? 1 : 0);
  p[9] = packet.distance_unit_mm;
  p[10] = static_cast<std::uint8_t>(returns);
  p[11] = 0x01;

  const double unit_m = packet.distance_unit_mm * 1.0e-3;
  constexpr double kMaxRaw = 65535.0;
  for (int b = 0; b < l.blocks; ++b) {
    const Xt32EncodeBlock& blk = packet.blocks[static_cast<std::size_t>(b)];
    std::uint8_t* q = p + l.header_size + l.block_size * static_cast<std::size_t>(b);
    store_le<std::uint16_t>(q, blk.azimuth_cdeg);
    for (int c = 0; c < l.channels; ++c) {
      const auto cu = static_cast<std::size_t>(c);
      std::uint8_t* u = q + 2 + l.unit_size * cu;
      const float r = blk.range_m[cu];
      std::uint16_t raw = 0;
      if (std::isfinite(r) && r > 0.0F) {
        raw = static_cast<std::uint16_t>(std::clamp(std::round(r / unit_m), 0.0, kMaxRaw));
      }
      store_le<std::uint16_t>(u, raw);
      u[2] = blk.intensity[cu];
    }
  }

  std::uint8_t* t = p + l.header_size + l.block_size * static_cast<std::size_t>(l.blocks);
  t[10] = static_cast<std::uint8_t>(packet.return_mode);
  store_le<std::uint16_t>(t + 11, packet.motor_rpm);
  t[13] = static_cast<std::uint8_t>(civil.year - kYearBase);
  t[14] = static_cast<std::uint8_t>(civil.month);
  t[15] = static_cast<std::uint8_t>(civil.day);
  t[16] = static_cast<std::uint8_t>(civil.hour);
  t[17] = static_cast<std::uint8_t>(civil.minute);
  t[18] = static_cast<std::uint8_t>(civil.second);
  store_le<std::uint32_t>(t + 19, static_cast<std::uint32_t>(total_us % kUsPerSecond));
  store_le<std::uint32_t>(t + 24, packet.sequence);
  return true;
}

}  // namespace liod::drivers::hesai
