#pragma once
/// @file pcd.hpp
/// Binary PCD (Point Cloud Library format, version 0.7) for LiDAR scans, with the fields
/// `x y z intensity t ring`: x, y, z, intensity as float32, t as float64 seconds since the scan's
/// start (exact to the nanosecond), ring as uint16. The scan's absolute start time is not part of
/// the PCD; recordings keep it in their index (see recording.hpp).

#include <expected>
#include <filesystem>
#include <string>

#include "liod/types/scan.hpp"

namespace liod::dataset {

/// Writes the points of a scan. Error text names the file.
std::expected<void, std::string> write_pcd(const std::filesystem::path& path,
                                           const LidarScan& scan);

/// Reads a binary or ASCII PCD with at least x y z. Optional fields: intensity (any numeric type),
/// t / time / timestamp (seconds since start, float or double), ring (any unsigned type); missing
/// ones read as 0. The result's start_ns/end_ns are 0 and the largest offset: callers set them.
std::expected<LidarScan, std::string> read_pcd(const std::filesystem::path& path);

}  // namespace liod::dataset
