#pragma once
/// @file packet_grid.hpp
/// Which firing groups each wire packet of a simulated LiDAR carries, as this library's writers
/// packetise them: Ouster 16 columns (columns_per_packet), VLP-16 24 firing sequences (12 blocks
/// of two), VLP-32C / HDL-32E 12, PandarXT32 8 columns, Mid-360 96 points; all on the global
/// firing grid from the first sweep. Packet loss (sim/recording_faults.hpp) is decided on this
/// grid, so the point clouds and the pcap lose the same firings.

#include <expected>
#include <string>

#include "liod/sim/recording_faults.hpp"
#include "liod/sim/scan_simulator.hpp"

namespace liod::simwire {

/// The packet grid of `lidar`'s model; an error names a model without a wire format.
std::expected<sim::PacketGrid, std::string> lidar_packet_grid(const sim::ScanSimulator& lidar);

/// Packets that cover every firing group of `lidar`'s sweeps.
std::uint64_t lidar_packet_count(const sim::ScanSimulator& lidar, const sim::PacketGrid& grid);

}  // namespace liod::simwire
