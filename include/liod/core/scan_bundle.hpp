#pragma once
/// @file scan_bundle.hpp

#include <vector>

#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"

namespace liod {

/// One LiDAR sweep with the IMU samples that cover it, as the estimator consumes it.
/// Stamps: the scan on the LiDAR clock, the IMU samples on the IMU clock (the estimator maps them
/// with its time offset). `imu` runs from the last sample at or before the previous bundle's end
/// (so propagation can start exactly there) to the first sample at or after this scan's end.
struct ScanBundle {
  LidarScan scan;
  std::vector<ImuSample> imu;
  bool imu_gap = false;  ///< two consecutive IMU samples in this bundle were too far apart
  /// No IMU data covers the sweep (the IMU stopped, the synchronizer released it without):
  /// `imu` is empty and the estimator predicts by constant velocity (LiDAR-only odometry).
  bool lidar_only = false;
};

}  // namespace liod
