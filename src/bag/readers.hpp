#pragma once
/// @file readers.hpp
/// The storage readers behind open_bag() (internal to liod_bag).

#include <expected>
#include <filesystem>
#include <memory>
#include <string>

#include "liod/bag/bag.hpp"

namespace liod::bag {

/// One rosbag2 sqlite3 file (.db3), opened read-only (immutable: read-only shared files work).
std::expected<std::unique_ptr<BagReader>, std::string> open_sqlite_bag(
    const std::filesystem::path& path);

/// One MCAP file.
std::expected<std::unique_ptr<BagReader>, std::string> open_mcap_bag(
    const std::filesystem::path& path);

/// One ROS 1 bag (format 2.0). Defined by ros1_bag.cpp when built (LIOD_BAG_HAVE_ROS1).
std::expected<std::unique_ptr<BagReader>, std::string> open_ros1_bag(
    const std::filesystem::path& path);

}  // namespace liod::bag
