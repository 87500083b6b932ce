#pragma once
/// @file bag_input.hpp
/// liod-replay's ROS bag input (liod/bag/bag.hpp): a LiDAR topic (PointCloud2, Livox CustomMsg,
/// or packet messages decoded by liod's own drivers) and an IMU topic (sensor_msgs/Imu, or an
/// Ouster's IMU packets), in arrival order with the bag's log times as the receive times.

#include <expected>
#include <filesystem>
#include <memory>
#include <string>

#include "liod-replay/inputs.hpp"
#include "liod/bag/ros_messages.hpp"
#include "liod/config/config.hpp"

namespace liod::tools {

/// Opens a bag. Topics not given are chosen when the bag has exactly one candidate (said in
/// `note`); otherwise the error lists the topics (name, type, count) and names the flag. Packet
/// topics are decoded with the config's lidar section; an Ouster's metadata may come from the
/// bag's metadata topic (std_msgs/String) when lidar.metadata is empty.
std::expected<std::unique_ptr<InputSource>, std::string> open_bag_input(
    const std::filesystem::path& path, config::LiodConfig& cfg, std::string& note,
    const BagInputOptions& options, bool external_imu);

}  // namespace liod::tools
