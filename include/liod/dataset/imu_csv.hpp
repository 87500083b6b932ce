#pragma once
/// @file imu_csv.hpp
/// IMU streams as CSV: a header line
/// `stamp_ns,gyro_x_radps,gyro_y_radps,gyro_z_radps,accel_x_mps2,accel_y_mps2,accel_z_mps2,saturated`
/// then one sample per line (stamp as an integer number of nanoseconds on the IMU's clock).

#include <expected>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "liod/types/imu_sample.hpp"

namespace liod::dataset {

std::expected<void, std::string> write_imu_csv(const std::filesystem::path& path,
                                               std::span<const ImuSample> samples);

/// Reads the format above; '#' lines are comments, the saturated column is optional. Errors name
/// the file and line.
std::expected<std::vector<ImuSample>, std::string> read_imu_csv(const std::filesystem::path& path);

}  // namespace liod::dataset
