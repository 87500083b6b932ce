#pragma once
/// @file ros_bag.hpp
/// liod-sim --bag: the recording directory written again as a ROS 2 bag of
/// sensor_msgs/msg/PointCloud2 (/ouster/points) and sensor_msgs/msg/Imu (/ouster/imu), as a
/// user's recorder of ouster-ros would write it (see tools/FORMATS.md for the exact layout).

#include <expected>
#include <filesystem>
#include <string>

#include "liod/bag/bag_writer.hpp"

namespace liod::tools {

struct RosBagOptions {
  std::filesystem::path path;  ///< FILE.mcap -> MCAP; anything else: a rosbag2 directory
  bag::McapCompression compression = bag::McapCompression::kZstd;
  double gyro_variance = 0.0;   ///< per axis, in the Imu messages' covariance diagonal [(rad/s)^2]
  double accel_variance = 0.0;  ///< [(m/s^2)^2]
};

struct RosBagSummary {
  std::size_t clouds = 0;
  std::size_t imu = 0;
  std::string storage;  ///< "mcap" or "sqlite3"
};

/// Reads DIR's scans and imu.csv back and writes them as the bag; the points are those of the
/// recording, in its order and frame.
std::expected<RosBagSummary, std::string> write_ros_bag(const std::filesystem::path& recording,
                                                        const RosBagOptions& options);

}  // namespace liod::tools
