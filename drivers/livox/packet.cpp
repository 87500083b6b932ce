/// @file packet.cpp
/// Livox SDK2 point / IMU packets: CRCs, header checks, point and IMU decoding.

#include <cmath>
#include <limits>

#include "liod/drivers/livox/livox.hpp"

namespace liod::drivers::livox {
namespace {

constexpr std::size_t kHighSize = 14;
constexpr std::size_t kLowSize = 8;
constexpr std::size_t kSphericalSize = 10;
constexpr std::size_t kDualSize = 28;
constexpr float kMmToM = 0.001F;
constexpr float kCmToM = 0.01F;
constexpr double kCdegToRad = 3.14159265358979323846 / 18000.0;
constexpr std::uint32_t kCrc32Polynomial = 0xEDB88320U;  // 0x04C11DB7 bit-reversed
constexpr std::uint16_t kCrc16Polynomial = 0x1021U;

// Slicing-by-8 tables: table[0] is the classic byte table, table[k][b] the CRC of byte b followed
// by k zero bytes, so eight input bytes are folded per step.
constexpr std::size_t kCrcSlices = 8;
using Crc32Tables = std::array<std::array<std::uint32_t, 256>, kCrcSlices>;
constexpr Crc32Tables make_crc32_tables() {
  Crc32Tables t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1U) != 0 ? (c >> 1) ^ kCrc32Polynomial : c >> 1;
    t[0][i] = c;
  }
  for (std::size_t k = 1; k < kCrcSlices; ++k) {
    for (std::size_t i = 0; i < 256; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFU];
  }
  return t;
}
constexpr Crc32Tables kCrc32Tables = make_crc32_tables();

// Common checks of a packet: header, data type, CRC. Reports a mismatch through crc_mismatch.
PacketStatus check_packet(Bytes payload, const DecoderConfig& config, bool want_points,
                          PacketHeader& header, bool& crc_mismatch) {
  crc_mismatch = false;
  const PacketStatus status = parse_header(payload, header);
  if (status != PacketStatus::kOk) return status;
  const bool is_imu = header.data_type == static_cast<std::uint8_t>(DataType::kImu);
  if (want_points == is_imu) return PacketStatus::kWrongDataType;
  if (want_points && header.time_interval_0p1us == 0 && header.dot_num > 1) {
    return PacketStatus::kBadTimeInterval;
  }
  if (want_points && config.max_point_period_ns > 0 && header.dot_num > 0 &&
      static_cast<std::int64_t>(header.time_interval_0p1us) * 100 >
          config.max_point_period_ns * header.dot_num) {
    return PacketStatus::kBadTimeInterval;
  }
  if (config.crc != CrcPolicy::kIgnore) {
    crc_mismatch = packet_crc32(payload) != header.crc32;
    if (crc_mismatch && config.crc == CrcPolicy::kEnforce) return PacketStatus::kBadCrc;
  }
  return PacketStatus::kOk;
}

bool tag_kept(const DecoderConfig& config, std::uint8_t tag) {
  if (!config.fast_lio_tag_filter) return true;
  const std::uint8_t ret = tag & 0x30U;
  return ret == 0x00U || ret == 0x10U;
}

}  // namespace

std::size_t record_size(std::uint8_t data_type) {
  switch (static_cast<DataType>(data_type)) {
    case DataType::kImu:
      return kImuRecordSize;
    case DataType::kCartesianHigh:
      return kHighSize;
    case DataType::kCartesianLow:
      return kLowSize;
    case DataType::kSpherical:
      return kSphericalSize;
    case DataType::kDualEcho:
      return kDualSize;
  }
  return 0;
}

std::uint16_t crc16_ccitt_false(Bytes data) {
  std::uint16_t crc = 0xFFFFU;
  for (const std::uint8_t byte : data) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint16_t>(byte) << 8));
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000U) != 0 ? static_cast<std::uint16_t>((crc << 1) ^ kCrc16Polynomial)
                                 : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

std::uint32_t crc32_iso_hdlc(Bytes data) {
  const auto& t = kCrc32Tables;
  std::uint32_t crc = 0xFFFFFFFFU;
  const std::uint8_t* p = data.data();
  std::size_t n = data.size();
  for (; n >= kCrcSlices; n -= kCrcSlices, p += kCrcSlices) {
    const std::uint32_t lo = crc ^ load_le<std::uint32_t>(p);
    const std::uint32_t hi = load_le<std::uint32_t>(p + 4);
    crc = t[7][lo & 0xFFU] ^ t[6][(lo >> 8) & 0xFFU] ^ t[5][(lo >> 16) & 0xFFU] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFFU] ^ t[2][(hi >> 8) & 0xFFU] ^ t[1][(hi >> 16) & 0xFFU] ^ t[0][hi >> 24];
  }
  for (; n > 0; --n, ++p) crc = (crc >> 8) ^ t[0][(crc ^ *p) & 0xFFU];
  return crc ^ 0xFFFFFFFFU;
}

std::string_view to_string(PacketStatus status) {
  switch (status) {
    case PacketStatus::kOk:
      return "ok";
    case PacketStatus::kTooShort:
      return "too short";
    case PacketStatus::kBadLength:
      return "bad length";
    case PacketStatus::kUnknownDataType:
      return "unknown data_type";
    case PacketStatus::kWrongDataType:
      return "wrong data_type";
    case PacketStatus::kBadCrc:
      return "bad crc32";
    case PacketStatus::kBadTimestamp:
      return "bad timestamp";
    case PacketStatus::kBadTimeInterval:
      return "bad time_interval";
    case PacketStatus::kNonFinite:
      return "non-finite value";
  }
  return "unknown status";
}

PacketStatus parse_header(Bytes payload, PacketHeader& out) {
  if (payload.size() < kHeaderSize) return PacketStatus::kTooShort;
  const std::uint8_t* p = payload.data();
  PacketHeader h;
  h.version = p[offset::kVersion];
  h.length = load_le<std::uint16_t>(p + offset::kLength);
  h.time_interval_0p1us = load_le<std::uint16_t>(p + offset::kTimeInterval);
  h.dot_num = load_le<std::uint16_t>(p + offset::kDotNum);
  h.udp_cnt = load_le<std::uint16_t>(p + offset::kUdpCnt);
  h.frame_cnt = p[offset::kFrameCnt];
  h.data_type = p[offset::kDataType];
  h.time_type = p[offset::kTimeType];
  h.crc32 = load_le<std::uint32_t>(p + offset::kCrc32);
  const auto stamp = load_le<std::uint64_t>(p + offset::kTimestamp);
  if (h.length < kHeaderSize) return PacketStatus::kBadLength;
  if (payload.size() < h.length) return PacketStatus::kTooShort;
  const std::size_t rec = record_size(h.data_type);
  if (rec == 0) return PacketStatus::kUnknownDataType;
  if (static_cast<std::size_t>(h.length) != kHeaderSize + rec * h.dot_num) {
    return PacketStatus::kBadLength;
  }
  if (stamp > static_cast<std::uint64_t>(std::numeric_limits<StampNs>::max())) {
    return PacketStatus::kBadTimestamp;
  }
  h.timestamp_ns = static_cast<StampNs>(stamp);
  out = h;
  return PacketStatus::kOk;
}

std::uint32_t packet_crc32(Bytes packet) {
  std::size_t end = packet.size();
  std::uint16_t length = 0;
  if (read_le(packet, offset::kLength, length) && length <= end) end = length;
  if (end <= offset::kTimestamp) return crc32_iso_hdlc({});
  return crc32_iso_hdlc(packet.subspan(offset::kTimestamp, end - offset::kTimestamp));
}

StampNs record_time_ns(const PacketHeader& header, std::uint32_t i) {
  if (header.dot_num == 0) return header.timestamp_ns;
  const std::int64_t span_ns = static_cast<std::int64_t>(header.time_interval_0p1us) * 100;
  const std::int64_t n = header.dot_num;
  return header.timestamp_ns + (2 * static_cast<std::int64_t>(i) * span_ns + n) / (2 * n);
}

PacketStatus decode_points(Bytes payload, const DecoderConfig& config, std::vector<Point>& out,
                           PacketHeader* header_out, DecodeCounts* counts_out) {
  PacketHeader h;
  bool crc_mismatch = false;
  const PacketStatus status = check_packet(payload, config, true, h, crc_mismatch);
  DecodeCounts counts;
  counts.crc_mismatch = crc_mismatch;
  if (status != PacketStatus::kOk) {
    if (counts_out != nullptr) *counts_out = counts;
    return status;
  }
  const std::uint8_t* data = payload.data() + offset::kData;
  const auto type = static_cast<DataType>(h.data_type);
  const std::size_t rec = record_size(h.data_type);

  auto emit = [&](float x, float y, float z, std::uint8_t refl, std::uint8_t tag, std::uint32_t i,
                  std::uint8_t echo, StampNs t) {
    if (!tag_kept(config, tag)) {
      ++counts.tag_rejected;
      return;
    }
    Point& q = out.emplace_back();
    q.x = x;
    q.y = y;
    q.z = z;
    q.reflectivity = refl;
    q.tag = tag;
    q.line = static_cast<std::uint8_t>(i % kMid360Lines);
    q.echo = echo;
    q.index = static_cast<std::uint16_t>(i);
    q.stamp_ns = t;
  };

  for (std::uint32_t i = 0; i < h.dot_num; ++i) {
    const std::uint8_t* r = data + i * rec;
    const StampNs t = record_time_ns(h, i);
    switch (type) {
      case DataType::kCartesianHigh:
      case DataType::kDualEcho: {
        const int echoes = type == DataType::kDualEcho ? 2 : 1;
        for (int e = 0; e < echoes; ++e) {
          const std::uint8_t* s = r + static_cast<std::size_t>(e) * kHighSize;
          const auto x = load_le<std::int32_t>(s);
          const auto y = load_le<std::int32_t>(s + 4);
          const auto z = load_le<std::int32_t>(s + 8);
          if (x == 0 && y == 0 && z == 0) {
            ++counts.zero_points;
            continue;
          }
          emit(static_cast<float>(x) * kMmToM, static_cast<float>(y) * kMmToM,
               static_cast<float>(z) * kMmToM, s[12], s[13], i, static_cast<std::uint8_t>(e), t);
        }
        break;
      }
      case DataType::kCartesianLow: {
        const auto x = load_le<std::int16_t>(r);
        const auto y = load_le<std::int16_t>(r + 2);
        const auto z = load_le<std::int16_t>(r + 4);
        if (x == 0 && y == 0 && z == 0) {
          ++counts.zero_points;
          break;
        }
        emit(static_cast<float>(x) * kCmToM, static_cast<float>(y) * kCmToM,
             static_cast<float>(z) * kCmToM, r[6], r[7], i, 0, t);
        break;
      }
      case DataType::kSpherical: {
        const auto depth_mm = load_le<std::uint32_t>(r);
        if (depth_mm == 0) {
          ++counts.zero_points;
          break;
        }
        // theta: zenith angle, phi: azimuth [0.01 deg] (drivers/FORMATS.md §3.3).
        const double theta = load_le<std::uint16_t>(r + 4) * kCdegToRad;
        const double phi = load_le<std::uint16_t>(r + 6) * kCdegToRad;
        const double d = static_cast<double>(depth_mm) * 1e-3;
        emit(static_cast<float>(d * std::sin(theta) * std::cos(phi)),
             static_cast<float>(d * std::sin(theta) * std::sin(phi)),
             static_cast<float>(d * std::cos(theta)), r[8], r[9], i, 0, t);
        break;
      }
      case DataType::kImu:
        break;
    }
  }
  if (header_out != nullptr) *header_out = h;
  if (counts_out != nullptr) *counts_out = counts;
  return PacketStatus::kOk;
}

PacketStatus decode_imu(Bytes payload, const DecoderConfig& config, ImuSample& out,
                        PacketHeader* header_out, bool* crc_mismatch_out) {
  PacketHeader h;
  bool crc_mismatch = false;
  const PacketStatus status = check_packet(payload, config, false, h, crc_mismatch);
  if (crc_mismatch_out != nullptr) *crc_mismatch_out = crc_mismatch;
  if (status != PacketStatus::kOk) return status;
  if (h.dot_num < 1) return PacketStatus::kBadLength;
  const std::uint8_t* r = payload.data() + offset::kData;
  ImuSample s;
  s.stamp_ns = h.timestamp_ns;
  for (int axis = 0; axis < 3; ++axis) {
    const auto k = static_cast<std::size_t>(axis) * 4;
    s.gyro_radps[axis] = static_cast<double>(load_le<float>(r + k));
    s.accel_mps2[axis] = static_cast<double>(load_le<float>(r + 12 + k)) * kStandardGravityMps2;
  }
  if (!s.gyro_radps.allFinite() || !s.accel_mps2.allFinite()) return PacketStatus::kNonFinite;
  s.saturated = false;
  out = s;
  if (header_out != nullptr) *header_out = h;
  return PacketStatus::kOk;
}

}  // namespace liod::drivers::livox
