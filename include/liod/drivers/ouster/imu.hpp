#pragma once
/// @file imu.hpp
/// Ouster IMU packets (drivers/FORMATS.md §2.6) to ImuSample in the IMU frame (m/s^2, rad/s),
/// stamped on the lidar clock (timestamp_mode). Pure functions: thread-safe.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "liod/drivers/bytes.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::drivers::ouster {

inline constexpr std::size_t kLegacyImuPacketBytes = 48;

enum class ImuStatus : std::uint8_t {
  kOk,
  kWrongSize,  ///< length differs from the profile's packet size
  kBadCrc,     ///< footer CRC-64 mismatch (ACCEL32_GYRO32_NMEA, STANDARD header)
  kNoValid,    ///< no measurement with status bit0 set
};
[[nodiscard]] std::string_view to_string(ImuStatus s);

/// Bytes of an ACCEL32_GYRO32_NMEA packet with `measurements` samples.
[[nodiscard]] constexpr std::size_t nmea_imu_packet_bytes(int measurements) {
  constexpr std::size_t kHeaderAndNmea = 132;
  constexpr std::size_t kMeasurement = 36;
  constexpr std::size_t kFooter = 32;
  return kHeaderAndNmea + kMeasurement * static_cast<std::size_t>(measurements) + kFooter;
}

/// LEGACY 48-byte packet: accel in g and gyro in deg/s converted to m/s^2 and rad/s ([OUS-SDK]
/// packet.cpp L102-148); stamp = mean of the accelerometer and gyroscope read times [ns].
[[nodiscard]] ImuStatus decode_legacy_imu(Bytes data, ImuSample& out);

/// Writes `in` as a LEGACY 48-byte packet (accel in g, gyro in deg/s, both read times and the
/// system time = in.stamp_ns), e.g. for a simulator. False when `out` is not 48 bytes.
[[nodiscard]] bool encode_legacy_imu(const ImuSample& in, std::span<std::uint8_t> out);

/// ACCEL32_GYRO32_NMEA packet with `measurements` samples (imu_measurements_per_packet): writes
/// the valid ones to out[0 .. count) (stamp = the measurement's timestamp [ns]). `check_crc`
/// verifies the CRC-64 footer (STANDARD header). `out` must hold `measurements` samples.
[[nodiscard]] ImuStatus decode_nmea_imu(Bytes data, int measurements, bool check_crc,
                                        std::span<ImuSample> out, std::size_t& count);

}  // namespace liod::drivers::ouster
