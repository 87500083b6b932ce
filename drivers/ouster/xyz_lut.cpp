#include "liod/drivers/ouster/xyz_lut.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

namespace liod::drivers::ouster {
namespace {
constexpr double kMmToM = 1e-3;
constexpr double kDegToRad = std::numbers::pi / 180.0;
}  // namespace

std::expected<XyzLut, std::string> XyzLut::create(const Metadata& meta) {
  const int h = meta.pixels_per_column;
  const int w = meta.columns_per_frame;
  if (h <= 0 || w <= 0) return std::unexpected(std::string("metadata has no data format"));
  if (meta.beam_altitude_angles_deg.size() != static_cast<std::size_t>(h) ||
      meta.beam_azimuth_angles_deg.size() != static_cast<std::size_t>(h)) {
    return std::unexpected("beam angle tables have " +
                           std::to_string(meta.beam_altitude_angles_deg.size()) + " entries, " +
                           "pixels_per_column is " + std::to_string(h));
  }
  XyzLut lut;
  lut.rows_ = h;
  lut.columns_ = w;
  const auto n = static_cast<std::size_t>(h) * static_cast<std::size_t>(w);
  lut.direction_.resize(n);
  lut.offset_m_.resize(n);
  // drivers/FORMATS.md §2.8: n = beam_to_lidar[0][3], z0 = beam_to_lidar[2][3].
  const double beam_n_mm = meta.beam_to_lidar_transform(0, 3);
  const double beam_z0_mm = meta.beam_to_lidar_transform(2, 3);
  const double beam_len_mm = beam_z0_mm == 0.0 ? beam_n_mm : std::hypot(beam_n_mm, beam_z0_mm);
  const Eigen::Matrix3d R_sensor_lidar = meta.lidar_to_sensor_transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t_sensor_lidar_mm = meta.lidar_to_sensor_transform.topRightCorner<3, 1>();
  for (int v = 0; v < w; ++v) {
    const double theta_e = 2.0 * std::numbers::pi * (1.0 - static_cast<double>(v) / w);
    for (int u = 0; u < h; ++u) {
      const auto k = static_cast<std::size_t>(u);
      const double theta_a = -meta.beam_azimuth_angles_deg[k] * kDegToRad;
      const double phi = meta.beam_altitude_angles_deg[k] * kDegToRad;
      const Eigen::Vector3d d(std::cos(theta_e + theta_a) * std::cos(phi),
                              std::sin(theta_e + theta_a) * std::cos(phi), std::sin(phi));
      const Eigen::Vector3d o_mm(std::cos(theta_e) * beam_n_mm - d.x() * beam_len_mm,
                                 std::sin(theta_e) * beam_n_mm - d.y() * beam_len_mm,
                                 -d.z() * beam_len_mm + beam_z0_mm);
      const auto i = static_cast<std::size_t>(v * h + u);
      lut.direction_[i] = (R_sensor_lidar * d * kMmToM).cast<float>();
      lut.offset_m_[i] = ((R_sensor_lidar * o_mm + t_sensor_lidar_mm) * kMmToM).cast<float>();
    }
  }
  std::vector<int> order(static_cast<std::size_t>(h));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return meta.beam_altitude_angles_deg[static_cast<std::size_t>(a)] <
           meta.beam_altitude_angles_deg[static_cast<std::size_t>(b)];
  });
  lut.ring_.resize(static_cast<std::size_t>(h));
  for (std::size_t rank = 0; rank < order.size(); ++rank) {
    lut.ring_[static_cast<std::size_t>(order[rank])] = static_cast<std::uint16_t>(rank);
  }
  return lut;
}

std::size_t XyzLut::append_points(const LidarPacket& packet, StampNs sweep_start_ns,
                                  std::vector<LidarPoint>& out) const {
  const std::size_t before = out.size();
  const std::size_t rows = static_cast<std::size_t>(rows_);
  if (packet.range_mm.size() != packet.columns.size() * rows ||
      packet.reflectivity.size() != packet.range_mm.size()) {
    return 0;
  }
  for (std::size_t c = 0; c < packet.columns.size(); ++c) {
    const ColumnHeader& h = packet.columns[c];
    if (!h.valid || h.measurement_id >= columns_) continue;
    const auto t_ns = static_cast<StampNs>(h.timestamp_ns);
    const StampNs dt_ns = t_ns - sweep_start_ns;
    if (dt_ns < 0 || dt_ns > std::numeric_limits<std::uint32_t>::max()) continue;
    for (std::size_t r = 0; r < rows; ++r) {
      const std::uint32_t range = packet.range_mm[c * rows + r];
      if (range == 0) continue;
      const Eigen::Vector3f p = point_sensor_m(static_cast<int>(r), h.measurement_id, range);
      LidarPoint lp;
      lp.x = p.x();
      lp.y = p.y();
      lp.z = p.z();
      lp.intensity = static_cast<float>(packet.reflectivity[c * rows + r]);
      lp.offset_ns = static_cast<std::uint32_t>(dt_ns);
      lp.ring = ring_[r];
      out.push_back(lp);
    }
  }
  return out.size() - before;
}

}  // namespace liod::drivers::ouster
