#pragma once
/// @file stamp.hpp
/// Time in liod is an int64 count of nanoseconds on a named clock; per-point times inside a scan
/// are uint32 nanosecond offsets from the scan's start. Floating-point seconds appear only at the
/// edges (file formats, printing).

#include <cmath>
#include <cstdint>

namespace liod {

/// Nanoseconds since the epoch of the clock the value comes from.
using StampNs = std::int64_t;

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
