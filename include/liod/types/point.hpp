#pragma once
/// @file point.hpp

#include <cstdint>

namespace liod {

/// One LiDAR return in the LiDAR frame at its own firing time (not deskewed).
struct LidarPoint {
  float x = 0.0F;               ///< [m]
  float y = 0.0F;               ///< [m]
  float z = 0.0F;               ///< [m]
  float intensity = 0.0F;       ///< reflectivity / intensity, sensor units
  std::uint32_t offset_ns = 0;  ///< firing time minus the scan's start time [ns]
  std::uint16_t ring = 0;       ///< beam index, 0 = lowest elevation
};

}  // namespace liod
