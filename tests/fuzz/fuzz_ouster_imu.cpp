/// @file fuzz_ouster_imu.cpp
/// Ouster IMU packets: the input is one packet, decoded as LEGACY and as ACCEL32_GYRO32_NMEA
/// with 1, 8 (the real capture's count) and 16 measurements, with and without the CRC check.

#include <array>
#include <cmath>

#include "fuzz_common.hpp"
#include "liod/drivers/ouster/imu.hpp"

namespace ouster = liod::drivers::ouster;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const liod::fuzz::Bytes packet(data, size);
  liod::ImuSample sample;
  const ouster::ImuStatus legacy = ouster::decode_legacy_imu(packet, sample);
  check(!ouster::to_string(legacy).empty(), "ouster imu: status has a name");
  if (legacy == ouster::ImuStatus::kOk) {
    check(size == ouster::kLegacyImuPacketBytes, "ouster legacy imu: ok only for 48 bytes");
  }

  std::array<liod::ImuSample, 16> samples{};
  for (const int measurements : {1, 8, 16}) {
    for (const bool crc : {false, true}) {
      std::size_t count = 0;
      const ouster::ImuStatus status = ouster::decode_nmea_imu(
          packet, measurements, crc,
          std::span<liod::ImuSample>(samples.data(), static_cast<std::size_t>(measurements)),
          count);
      if (status == ouster::ImuStatus::kOk) {
        check(size == ouster::nmea_imu_packet_bytes(measurements),
              "ouster nmea imu: ok only for the profile's size");
        check(count >= 1 && count <= static_cast<std::size_t>(measurements),
              "ouster nmea imu: 1 <= count <= measurements");
      }
    }
  }
  return 0;
}
