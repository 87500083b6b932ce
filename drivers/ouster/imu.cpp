#include "liod/drivers/ouster/imu.hpp"

#include <bit>
#include <numbers>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/ouster/packet.hpp"

namespace liod::drivers::ouster {
namespace {

constexpr double kStandardGravity_mps2 = 9.80665;
constexpr double kDegToRad = std::numbers::pi / 180.0;

// LEGACY IMU offsets (drivers/FORMATS.md §2.6).
constexpr std::size_t kLegacySystemTime = 0;
constexpr std::size_t kLegacyAccelTime = 8;
constexpr std::size_t kLegacyGyroTime = 16;
constexpr std::size_t kLegacyAccel = 24;
constexpr std::size_t kLegacyGyro = 36;
constexpr std::size_t kFloatBytes = 4;

// ACCEL32_GYRO32_NMEA offsets.
constexpr std::size_t kNmeaFirstMeasurement = 132;
constexpr std::size_t kNmeaMeasurementBytes = 36;
constexpr std::size_t kMeasTimestamp = 0;
constexpr std::size_t kMeasStatus = 10;
constexpr std::size_t kMeasAccel = 12;
constexpr std::size_t kMeasGyro = 24;
constexpr std::uint16_t kMeasValid = 0x1;
constexpr std::size_t kCrcBytes = 8;

Eigen::Vector3d load_vec3f(const std::uint8_t* p) {
  return {load_le<float>(p), load_le<float>(p + kFloatBytes), load_le<float>(p + 2 * kFloatBytes)};
}

void store_u64(std::uint8_t* p, std::uint64_t v) {
  store_uint_le(p, v, sizeof(v));
}

void store_vec3f(std::uint8_t* p, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    const auto bits = std::bit_cast<std::uint32_t>(static_cast<float>(v[i]));
    store_uint_le(p + static_cast<std::size_t>(i) * kFloatBytes, bits, kFloatBytes);
  }
}

}  // namespace

bool encode_legacy_imu(const ImuSample& in, std::span<std::uint8_t> out) {
  if (out.size() != kLegacyImuPacketBytes) return false;
  std::uint8_t* p = out.data();
  const auto t = static_cast<std::uint64_t>(in.stamp_ns);
  store_u64(p + kLegacySystemTime, t);
  store_u64(p + kLegacyAccelTime, t);
  store_u64(p + kLegacyGyroTime, t);
  store_vec3f(p + kLegacyAccel, in.accel_mps2 / kStandardGravity_mps2);
  store_vec3f(p + kLegacyGyro, in.gyro_radps / kDegToRad);
  return true;
}

std::string_view to_string(ImuStatus s) {
  switch (s) {
    case ImuStatus::kOk:
      return "ok";
    case ImuStatus::kWrongSize:
      return "wrong size";
    case ImuStatus::kBadCrc:
      return "CRC-64 mismatch";
    case ImuStatus::kNoValid:
      return "no valid measurement";
  }
  return "unknown";
}

ImuStatus decode_legacy_imu(Bytes data, ImuSample& out) {
  if (data.size() != kLegacyImuPacketBytes) return ImuStatus::kWrongSize;
  const std::uint8_t* p = data.data();
  const std::uint64_t accel_t = load_le<std::uint64_t>(p + kLegacyAccelTime);
  const std::uint64_t gyro_t = load_le<std::uint64_t>(p + kLegacyGyroTime);
  out.stamp_ns = static_cast<StampNs>(accel_t / 2 + gyro_t / 2 + (accel_t % 2 + gyro_t % 2) / 2);
  out.accel_mps2 = load_vec3f(p + kLegacyAccel) * kStandardGravity_mps2;
  out.gyro_radps = load_vec3f(p + kLegacyGyro) * kDegToRad;
  out.saturated = false;
  return ImuStatus::kOk;
}

ImuStatus decode_nmea_imu(Bytes data, int measurements, bool check_crc, std::span<ImuSample> out,
                          std::size_t& count) {
  count = 0;
  if (measurements <= 0 || data.size() != nmea_imu_packet_bytes(measurements) ||
      out.size() < static_cast<std::size_t>(measurements)) {
    return ImuStatus::kWrongSize;
  }
  const std::uint8_t* p = data.data();
  if (check_crc) {
    const std::size_t body = data.size() - kCrcBytes;
    if (crc64_xz(data.first(body)) != load_le<std::uint64_t>(p + body)) return ImuStatus::kBadCrc;
  }
  for (int i = 0; i < measurements; ++i) {
    const std::uint8_t* m =
        p + kNmeaFirstMeasurement + static_cast<std::size_t>(i) * kNmeaMeasurementBytes;
    if ((load_le<std::uint16_t>(m + kMeasStatus) & kMeasValid) == 0) continue;
    ImuSample& s = out[count++];
    s.stamp_ns = static_cast<StampNs>(load_le<std::uint64_t>(m + kMeasTimestamp));
    s.accel_mps2 = load_vec3f(m + kMeasAccel);
    s.gyro_radps = load_vec3f(m + kMeasGyro);
    s.saturated = false;
  }
  return count == 0 ? ImuStatus::kNoValid : ImuStatus::kOk;
}

}  // namespace liod::drivers::ouster
