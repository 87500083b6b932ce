#pragma once
/// @file imu_sample.hpp

#include <Eigen/Core>

#include "liod/types/stamp.hpp"

namespace liod {

/// One IMU measurement in the IMU frame.
struct ImuSample {
  StampNs stamp_ns = 0;                                  ///< sample time on the IMU's clock [ns]
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();  ///< angular rate [rad/s]
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();  ///< specific force [m/s^2]
  bool saturated = false;  ///< true when any axis hit the sensor's measurement range
};

}  // namespace liod
