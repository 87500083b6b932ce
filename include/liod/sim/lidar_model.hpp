#pragma once
/// @file lidar_model.hpp
/// Geometry and timing of the LiDARs liod supports, as the simulator fires them.
///
/// Spinning sensors (Ouster OS1, Velodyne) fire "firing groups" (an Ouster column, a Velodyne
/// firing sequence) at a fixed period while the head rotates at a constant rate; each beam of a
/// group has its own elevation, horizontal offset and time offset within the group. The Livox
/// Mid-360 has a non-repetitive pattern of 4 lines at 200k points/s.
///
/// Frames. Every model reports points in its own output frame, the one its driver reports:
///  - Ouster: the *sensor* frame (x forward, away from the connector; z up). Internally the beams
///    are defined in the Ouster *lidar* frame (x towards the connector) exactly as the Ouster
///    documentation's range-to-XYZ formula (beam origin offset included), then mapped by the
///    default lidar_to_sensor transform (180 deg about z, +36.18 mm in z).
///  - Velodyne: the ROS convention (x forward, y left, z up); the head turns clockwise seen from
///    above, azimuth 0 = +x, and a sweep starts at azimuth 0.
///  - Livox: the point-cloud frame (x forward, z up).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace liod::sim {

enum class LidarPattern { kSpinning, kLivox };

/// One beam of a spinning sensor, in data-slot order.
struct Beam {
  double elevation_rad = 0.0;        ///< above the horizontal plane
  double azimuth_offset_rad = 0.0;   ///< added to the head angle, positive = counter-clockwise
  std::uint32_t time_offset_ns = 0;  ///< firing time within the group [ns]
};

struct LidarModel {
  std::string name;  ///< as the vendor writes it, e.g. "OS1-64", "VLP-16", "Mid-360"
  LidarPattern pattern = LidarPattern::kSpinning;
  double frame_rate_hz = 10.0;
  double min_range_m = 0.3;
  double max_range_m = 120.0;
  double range_resolution_m = 0.001;  ///< ranges are quantised to this
  double range_sigma_m = 0.01;        ///< typical 1-sigma range noise (the simulator's default)

  // Spinning sensors.
  std::vector<Beam> beams;
  std::vector<std::uint16_t> ring_of_beam;  ///< ring index, 0 = lowest elevation
  double group_period_ns = 0.0;             ///< time between firing groups [ns] (may be fractional)
  /// Groups per sweep when the sweep is a fixed number of groups (Ouster columns_per_frame);
  /// 0 when a sweep is cut by the azimuth wrap (Velodyne).
  int groups_per_sweep = 0;
  bool clockwise = true;              ///< direction of the head's rotation seen from above
  double beam_origin_offset_m = 0.0;  ///< Ouster lidar_origin_to_beam_origin
  Eigen::Isometry3d T_output_internal = Eigen::Isometry3d::Identity();  ///< Ouster lidar->sensor

  // Livox.
  double points_per_second = 200'000.0;
  int lines = 4;
  double fov_min_elevation_rad = 0.0;
  double fov_max_elevation_rad = 0.0;

  std::size_t num_beams() const { return beams.size(); }
};

/// The model by name: "OS1-64", "OS1-128" (mode "512x10", "1024x10", "2048x10", "512x20",
/// "1024x20"), "VLP-16", "VLP-32C", "HDL-32E" (mode "600rpm".."1200rpm" or "10", "20" Hz; default
/// 10 Hz), "Mid-360" (10 Hz). Returns false and an error naming the allowed values otherwise.
bool make_lidar_model(std::string_view name, std::string_view mode, LidarModel& out,
                      std::string& error);

/// The names make_lidar_model accepts.
std::vector<std::string> lidar_model_names();

}  // namespace liod::sim
