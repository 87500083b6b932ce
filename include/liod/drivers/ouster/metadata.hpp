#pragma once
/// @file metadata.hpp
/// Ouster sensor metadata (the JSON the sensor serves, or a reduced config), normalised into one
/// struct for the nested layout of firmware 2.x/3.x and the legacy flat layout of 1.12-1.14.
/// Field meanings: drivers/FORMATS.md §2.7. Pure data; thread-safe to share once loaded.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <expected>
#include <string>
#include <string_view>
#include <vector>

namespace liod::drivers::ouster {

/// Everything the decoder needs from the metadata JSON.
struct Metadata {
  std::string prod_line;      ///< e.g. "OS-1-64"; empty in reduced configs
  std::uint64_t serial = 0;   ///< sensor_info.prod_sn (40 bits in packet headers), 0 = unknown
  std::uint32_t init_id = 0;  ///< sensor_info.initialization_id (24 bits), 0 = unknown
  std::string udp_profile_lidar = "LEGACY";
  std::string udp_profile_imu = "LEGACY";
  std::string header_type = "STANDARD";  ///< STANDARD or FUSA
  std::string lidar_mode;                ///< e.g. "1024x10"
  double fps = 0.0;                      ///< frames per second
  int columns_per_frame = 0;             ///< W
  int columns_per_packet = 16;
  int pixels_per_column = 0;               ///< H (beam count)
  std::array<int, 2> column_window{0, 0};  ///< first/last valid measurement id (may wrap)
  std::vector<int> pixel_shift_by_row;     ///< destagger shift per row
  std::vector<double> beam_altitude_angles_deg;
  std::vector<double> beam_azimuth_angles_deg;
  double lidar_origin_to_beam_origin_mm = 0.0;
  Eigen::Matrix4d beam_to_lidar_transform = Eigen::Matrix4d::Identity();    ///< translation [mm]
  Eigen::Matrix4d lidar_to_sensor_transform = Eigen::Matrix4d::Identity();  ///< T_sensor_lidar [mm]
  Eigen::Matrix4d imu_to_sensor_transform = Eigen::Matrix4d::Identity();    ///< T_sensor_imu [mm]
  int udp_port_lidar = 7502;
  int udp_port_imu = 7503;
  int imu_measurements_per_packet = 1;
  /// Firmware version from image_rev ("...-v3.2.0...") or build_rev ("v2.3.0"); 0.0 = unknown.
  int firmware_major = 0;
  int firmware_minor = 0;
  bool legacy_layout = false;  ///< true when the JSON used the flat pre-2.0 layout
};

/// Parses metadata JSON text; `source` names the file in error messages.
/// Errors name the source and the offending key; malformed input never throws.
[[nodiscard]] std::expected<Metadata, std::string> parse_metadata(std::string_view json_text,
                                                                  std::string_view source);

/// Reads and parses a metadata file.
[[nodiscard]] std::expected<Metadata, std::string> load_metadata(const std::string& path);

}  // namespace liod::drivers::ouster
