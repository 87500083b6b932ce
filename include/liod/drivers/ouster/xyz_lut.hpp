#pragma once
/// @file xyz_lut.hpp
/// Range -> XYZ for Ouster sensors as a look-up table per (row, measurement id), following
/// drivers/FORMATS.md §2.8 ([OUS-SDK] xyzlut): ray direction and beam-origin offset in the lidar
/// frame, then lidar_to_sensor_transform, mm -> m. Immutable after construction: thread-safe.

#include <Eigen/Core>
#include <cstdint>
#include <expected>
#include <string>
#include <vector>

#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/types/point.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::ouster {

class XyzLut {
 public:
  /// Fails when the metadata's beam tables do not match its pixels_per_column / columns.
  [[nodiscard]] static std::expected<XyzLut, std::string> create(const Metadata& meta);

  [[nodiscard]] int rows() const { return rows_; }
  [[nodiscard]] int columns() const { return columns_; }

  /// Sensor-frame point [m] of `range_mm` on (row, measurement_id); both must be in range.
  [[nodiscard]] Eigen::Vector3f point_sensor_m(int row, int measurement_id,
                                               std::uint32_t range_mm) const {
    const auto i = static_cast<std::size_t>(measurement_id * rows_ + row);
    return direction_[i] * static_cast<float>(range_mm) + offset_m_[i];
  }

  /// Ring of a row: 0 = lowest elevation (rank of the row's altitude angle).
  [[nodiscard]] std::uint16_t ring(int row) const { return ring_[static_cast<std::size_t>(row)]; }

  /// Appends the first-return points of every valid column of `packet` with a non-zero range to
  /// `out` (sensor frame, m; intensity = reflectivity; offset_ns = column time - sweep_start_ns,
  /// columns earlier than the sweep start are skipped). Returns the number of points appended.
  std::size_t append_points(const LidarPacket& packet, StampNs sweep_start_ns,
                            std::vector<LidarPoint>& out) const;

 private:
  XyzLut() = default;

  int rows_ = 0;
  int columns_ = 0;
  std::vector<Eigen::Vector3f> direction_;  ///< sensor frame, metres per mm of range
  std::vector<Eigen::Vector3f> offset_m_;   ///< sensor frame [m]
  std::vector<std::uint16_t> ring_;
};

}  // namespace liod::drivers::ouster
