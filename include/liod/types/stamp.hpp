#pragma once
/// @file stamp.hpp
/// Time in liod is an int64 count of nanoseconds on a named clock; per-point times inside a scan
/// are uint32 nanosecond offsets from the scan's start. Floating-point seconds appear only at the
/// edges (file formats, printing).
///
/// Clocks. A stamp is only meaningful with its clock, and liod handles four: a sensor's own clock
/// (SensorNs), the host's monotonic clock (HostMonoNs), the host's realtime clock (HostRealNs)
/// and a sensor time placed on a host clock (MappedNs). The names are aliases of StampNs, not
/// distinct types: they say on the fields and parameters where the clock matters which clock a
/// value is on, and converting between clocks is the ClockMapper's job
/// (liod/core/clock_mapper.hpp), never an assignment. Plain StampNs is for stamps whose clock
/// depends on the sensor (a LiDAR scan is on the sensor's clock for Ouster and Livox, on HostRealNs
/// for Velodyne and Hesai) and for durations.

#include <cmath>
#include <cstdint>

namespace liod {

/// Nanoseconds since the epoch of the clock the value comes from.
using StampNs = std::int64_t;

/// A sensor's own clock [ns]: the stamps a LiDAR writes into its packets, an IMU's device time
/// (Xsens SampleTimeFine, CAN counters) converted to ns. Its epoch is the sensor's (boot, PTP).
using SensorNs = StampNs;

/// The host's monotonic clock [ns] (CLOCK_MONOTONIC, std::chrono::steady_clock): time-outs,
/// progress, stage timing. Never a data stamp.
using HostMonoNs = StampNs;

/// The host's realtime clock [ns since the Unix epoch] (CLOCK_REALTIME): the kernel's socket
/// receive stamps (SO_TIMESTAMPNS) of UDP datagrams and CAN frames, pcap capture times, and so
/// the clock of the sweeps of LiDARs stamped on arrival (Velodyne, Hesai) and of external IMUs.
using HostRealNs = StampNs;

/// A sensor time placed on a host clock [ns] (the ClockMapper's output: device time plus the
/// estimated offset; on HostRealNs in the daemon).
using MappedNs = StampNs;

inline constexpr StampNs kNsPerSecond = 1'000'000'000;

/// Seconds (double) from nanoseconds.
constexpr double to_seconds(StampNs ns) {
  return static_cast<double>(ns) * 1e-9;
}

/// Nanoseconds from seconds, rounded to the nearest nanosecond.
inline StampNs from_seconds(double s) {
  return static_cast<StampNs>(std::llround(s * 1e9));
}

}  // namespace liod
