#pragma once
/// @file arrival_offset.hpp
/// Tells a sensor clock that jumped ahead from data that arrived late. Each datum has a sensor
/// stamp and a host arrival time; their difference (host minus sensor) is the clocks' offset plus
/// the transport delay. Delays only ever add to it (a busy bus, a process stopped by SIGSTOP or a
/// debugger, kernel drops followed by a backlog), so the smallest difference seen is the offset
/// itself (the minimum-delay principle of clock_mapper.hpp). A sensor clock that jumps ahead by
/// J makes the difference fall J below that minimum, which no delay can do. Comparing host and
/// sensor *steps* between two data instead mistakes a receive gap for a jump: the datum before
/// the gap may have been completed (and stamped on arrival) only after it.
///
/// The floor follows the clocks' relative drift: it rises by at most `drift` (default 200 ppm)
/// of the sensor time that passes, and falls at once to any lower difference that is not a jump.
/// Pure logic, no clocks: fed by the caller.

#include <algorithm>
#include <cstdint>

#include "liod/types/stamp.hpp"

namespace liod {

class ArrivalOffsetTracker {
 public:
  /// jump_ns: a difference this far below the floor is a jump ahead [ns]; drift: relative rate
  /// of the clocks the floor follows upwards [s/s].
  explicit ArrivalOffsetTracker(StampNs jump_ns = kNsPerSecond, double drift = 2e-4)
      : jump_ns_(jump_ns), drift_(drift) {}

  /// How far the sensor clock jumped ahead at this datum [ns]: > 0 for a jump (the floor is not
  /// moved: the caller decides what follows, usually reset()), 0 otherwise (the floor updated).
  /// host_ns == 0 (no arrival time known) is never a jump.
  StampNs observe(StampNs sensor_ns, StampNs host_ns) {
    if (host_ns == 0) return 0;
    const StampNs diff = host_ns - sensor_ns;
    if (!have_) {
      have_ = true;
      floor_ = diff;
      last_sensor_ns_ = sensor_ns;
      return 0;
    }
    if (diff + jump_ns_ < floor_) return floor_ - diff;
    StampNs allowance = 0;
    if (sensor_ns > last_sensor_ns_) {
      allowance = static_cast<StampNs>(static_cast<double>(sensor_ns - last_sensor_ns_) * drift_);
      last_sensor_ns_ = sensor_ns;
    }
    floor_ = std::min(floor_ + allowance, diff);
    return 0;
  }

  /// Forgets the floor (after a reset, or once a jump has been acted on).
  void reset() { have_ = false; }

  /// The smallest host-minus-sensor difference, drift-corrected [ns] (valid once observed).
  [[nodiscard]] StampNs floor_ns() const { return floor_; }

 private:
  StampNs jump_ns_;
  double drift_;
  bool have_ = false;
  StampNs floor_ = 0;
  StampNs last_sensor_ns_ = 0;
};

}  // namespace liod
