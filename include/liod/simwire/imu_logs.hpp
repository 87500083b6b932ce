#pragma once
/// @file imu_logs.hpp
/// External-IMU logs of the simulated IMU stream, for LiDARs without a built-in IMU:
///  - a can-utils `candump -l` log of a J1939 IMU (ARI, PGN 61482, then ACCS, PGN 61485, per
///    sample; drivers/can imu_encoder), stamped with the host receive time on the LiDAR clock;
///  - an Xbus byte log of MTData2 messages as an MTi streams them (drivers/xsens xbus_log) with
///    a CSV of each message's host receive time on the LiDAR clock.
/// The simulator's IMU samples are on the IMU clock (LiDAR clock + clock_offset_ns); the host
/// receive time of sample i is stamp_i - clock_offset_ns + a fixed latency. Pure functions of
/// their inputs (thread-safe).

#include <cstdint>
#include <expected>
#include <filesystem>
#include <span>
#include <string>

#include "liod/types/imu_sample.hpp"
#include "liod/types/stamp.hpp"

namespace liod::simwire {

struct CandumpLogOptions {
  std::string interface = "can0";
  std::uint8_t source_address = 0x80;
  /// Sample time -> receive time of its ARI frame [ns].
  StampNs latency_ns = 500'000;
  /// ARI -> ACCS receive time: one 8-byte extended frame at 250 kbit/s (about 130 bits) [ns].
  StampNs frame_spacing_ns = 520'000;
  /// Per sample, a further host delay added to its receive time (an IMU delayed by the bus or
  /// the host, sim::imu_host_delays); empty: none, else one per sample [ns].
  std::span<const StampNs> host_delay_ns;
};

struct CandumpLogSummary {
  std::size_t frames = 0;
  std::size_t clamped_axes = 0;  ///< values beyond the J1939 ranges (written clamped)
};

/// Writes `path` (candump -l format) from `samples` (IMU clock). `clock_offset_ns` = IMU clock
/// minus LiDAR clock. Errors name the file, or a host_delay_ns of the wrong size.
std::expected<CandumpLogSummary, std::string> write_imu_candump(
    const std::filesystem::path& path, std::span<const ImuSample> samples, StampNs clock_offset_ns,
    const CandumpLogOptions& options = {});

struct XbusLogFileOptions {
  /// Sample time -> host receive time of its MTData2 message (USB / serial transfer) [ns].
  StampNs latency_ns = 1'000'000;
  /// Device time (SampleTimeFine x 100 us) at the simulation's start_ns: the MTi was powered on
  /// this long before the recording started [ns].
  StampNs device_uptime_at_start_ns = 60 * kNsPerSecond;
  /// Per sample, a further host delay added to its receive time (device time unchanged); empty:
  /// none, else one per sample [ns].
  std::span<const StampNs> host_delay_ns;
};

struct XbusLogSummary {
  std::size_t messages = 0;
  std::size_t bytes = 0;
};

/// Writes the Xbus byte log `xbus_path` (MTData2 with PacketCounter, SampleTimeFine, float32
/// Acceleration and RateOfTurn, StatusWord) and `times_path` (CSV header
/// `message,packet_counter,sample_time_fine,host_receive_ns`, one row per message in log order).
/// Device time of sample i = stamp_i - start_ns + device_uptime_at_start_ns. Errors name the file.
std::expected<XbusLogSummary, std::string> write_imu_xbus(const std::filesystem::path& xbus_path,
                                                          const std::filesystem::path& times_path,
                                                          std::span<const ImuSample> samples,
                                                          StampNs start_ns, StampNs clock_offset_ns,
                                                          const XbusLogFileOptions& options = {});

}  // namespace liod::simwire
