#pragma once
/// @file readers.hpp
/// The storage readers behind open_bag() (minimal on the ros1bag branch: the ROS 1 reader only;
/// the full file, with the sqlite3 and MCAP readers, comes from the rosbag2 branch).

#include <expected>
#include <filesystem>
#include <memory>
#include <string>

#include "liod/bag/bag.hpp"

namespace liod::bag {

/// A ROS 1 bag (format 2.0): ros1_bag.cpp.
std::expected<std::unique_ptr<BagReader>, std::string> open_ros1_bag(
    const std::filesystem::path& path);

}  // namespace liod::bag
