#include "liod/simwire/packet_grid.hpp"

#include <algorithm>
#include <cmath>

#include "liod/drivers/livox/livox.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"
#include "liod/simwire/hesai_wire.hpp"
#include "liod/simwire/ouster_wire.hpp"
#include "liod/simwire/velodyne_wire.hpp"

namespace liod::simwire {

std::expected<sim::PacketGrid, std::string> lidar_packet_grid(const sim::ScanSimulator& lidar) {
  const sim::LidarModel& m = lidar.config().model;
  sim::PacketGrid grid;
  grid.first_ns = lidar.config().first_sweep_ns;
  if (m.pattern == sim::LidarPattern::kLivox) {
    grid.group_period_ns = 1e9 / m.points_per_second;
    grid.groups_per_packet = drivers::livox::kMid360PointsPerPacket;
    return grid;
  }
  grid.group_period_ns = m.group_period_ns;
  for (const sim::Beam& b : m.beams) {
    grid.max_beam_offset_ns = std::max<StampNs>(grid.max_beam_offset_ns, b.time_offset_ns);
  }
  if (m.name == kXt32ModelName) {
    grid.groups_per_packet = HesaiWireWriter::kColumnsPerPacket;
    return grid;
  }
  if (auto v = velodyne_model_for(m)) {
    const std::uint64_t per_block = *v == drivers::velodyne::Model::kVlp16 ? 2 : 1;
    grid.groups_per_packet = per_block * drivers::velodyne::kBlocksPerPacket;
    return grid;
  }
  auto meta = ouster_metadata_for(m, Eigen::Isometry3d::Identity());
  if (!meta) return std::unexpected("no packet layout for " + m.name + ": " + meta.error());
  grid.groups_per_packet = static_cast<std::uint64_t>(meta->columns_per_packet);
  return grid;
}

std::uint64_t lidar_packet_count(const sim::ScanSimulator& lidar, const sim::PacketGrid& grid) {
  const double span = static_cast<double>(lidar.sweep_start_ns(lidar.num_sweeps()) - grid.first_ns);
  const double groups = std::ceil(span / grid.group_period_ns);
  return static_cast<std::uint64_t>(groups) / grid.groups_per_packet + 2;
}

}  // namespace liod::simwire
