#pragma once
/// @file scan.hpp

#include <vector>

#include "liod/types/point.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

/// One LiDAR sweep. Every point's time is start_ns + point.offset_ns; end_ns is the time of the
/// last firing of the sweep (not of the last returned point, which may have been dropped).
struct LidarScan {
  StampNs start_ns = 0;
  StampNs end_ns = 0;
  std::vector<LidarPoint> points;
};

}  // namespace liod
