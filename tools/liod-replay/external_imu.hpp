#pragma once
/// @file external_imu.hpp
/// liod-replay's external IMU logs (`--imu-input FILE`): the IMU of a LiDAR without one (VLP-16,
/// Hesai) recorded by its own device, read through liod's drivers and placed on the LiDAR's clock.
///   - imu.source = can: a can-utils `candump -l` log (J1939 ARI/ACCS or Xsens CAN output, per
///     imu.can_protocol / imu.can_source_address). The log's stamps are receive times on the
///     LiDAR's (host) clock; J1939 samples take them as they are, Xsens CAN samples with a
///     SampleTime are placed by the ClockMapper (10 kHz ticks + receive time).
///   - imu.source = xsens_serial / xsens_usb: an Xbus byte log FILE (MTData2 messages as the MTi
///     streamed them) and its receive times, <dir>/<stem>_xbus_times.csv (tools/FORMATS.md); each
///     sample's SampleTimeFine and receive time go through the ClockMapper.
/// Samples the ClockMapper cannot place (warm-up, duplicates, suspects) are dropped and counted,
/// never used with a wrong stamp.

#include <cstdint>
#include <expected>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "liod/config/config.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::tools {

struct ExternalImu {
  std::vector<ImuSample> samples;  ///< on the LiDAR's clock, increasing stamps
  nlohmann::json stats;            ///< reader, assembler and clock-mapper counters
};

/// Reads `path` as the log of the IMU cfg.imu.source names. Errors name the file (and line) or
/// the key (imu.source, imu.can_protocol) and its value.
std::expected<ExternalImu, std::string> read_external_imu(const std::filesystem::path& path,
                                                          const config::LiodConfig& cfg);

/// The receive-time file of an Xbus log: <dir>/<stem>_xbus_times.csv for <dir>/<stem>.xbus.
std::filesystem::path xbus_times_path(const std::filesystem::path& xbus_log);

}  // namespace liod::tools
