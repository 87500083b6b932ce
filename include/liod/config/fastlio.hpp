#pragma once
/// @file fastlio.hpp
/// FAST-LIO2 configuration files (hku-mars/FAST_LIO config/*.yaml, the ROS 1 layout, or the ROS 2
/// layout under `/**: ros__parameters:`) read as liod configurations, and written back as liod's.
///
/// The loader (config.hpp) recognises such a file by a FAST-LIO2 key in a section that liod
/// lacks (`common.lid_topic`, `preprocess.lidar_type`, `pcd_save.*`, `mapping.fov_degree`,
/// `publish.path_en`, ...) or the ROS 2 wrapper, and maps each key (config/FASTLIO.md has the
/// table): a key with a meaning in liod sets the liod key (lidar_type + scan_line -> lidar.model,
/// time_offset_lidar_to_imu -> mapping.time_offset with the sign flipped, the launch file's
/// top-level point_filter_num / max_iteration / filter_size_* / cube_side_length); a key of the
/// ROS node (topics, PCD saving, path and body-frame outputs, ...) is a warning saying what
/// replaces it and which liod key to set; a value liod cannot honour (a LiDAR it does not decode,
/// a non-rotation extrinsic_R, a wrong type) is an error with the file and line. liod keys may
/// stand in the same file (e.g. `lidar: {metadata: ...}` added to a FAST-LIO2 file); keys the
/// file omits keep liod's defaults, not FAST-LIO2's code defaults.
///
/// Thread-safety: pure functions over constant tables.

#include <span>
#include <string>
#include <string_view>

#include "liod/config/config.hpp"

namespace liod::config {

/// One FAST-LIO2 key liod reads, for documentation and its test.
struct FastLioKey {
  std::string_view key;   ///< dotted as in the YAML ("common.lid_topic", "point_filter_num")
  std::string_view liod;  ///< the liod key it sets, or "" when it only warns / is ignored
};

/// Every FAST-LIO2 key liod knows (config/FASTLIO.md documents each).
std::span<const FastLioKey> fastlio_keys();

/// A liod YAML file equivalent to `loaded` (as parse_config_with_warnings returned it): a header
/// naming `source_name` and listing the warnings as comments, then every key the document or
/// `--set` set and every key whose value differs from liod's default, each with print_config's
/// comments and the FAST-LIO2 key it came from; keys a warning asks to set are written commented
/// out beside them. Loading the text gives `loaded.config` exactly (print_config equal).
std::string print_imported_config(const LoadedConfig& loaded, std::string_view source_name,
                                  const ConfigRegistry& registry = default_registry());

}  // namespace liod::config
