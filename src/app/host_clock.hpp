#pragma once
/// @file host_clock.hpp
/// The daemon's two host clocks, in ns: steady (time-outs, progress, stage timing) and realtime
/// (CLOCK_REALTIME: the clock of the kernel's socket receive stamps, SO_TIMESTAMPNS, hence of the
/// Velodyne / Hesai sweeps, of external IMUs placed on the host clock and of the latency
/// statistics).

#include <time.h>

#include <chrono>

#include "liod/types/stamp.hpp"

namespace liod::app {

inline HostMonoNs steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

inline HostRealNs realtime_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

}  // namespace liod::app
