#pragma once
/// @file ouster_wire.hpp
/// Turns simulated Ouster sweeps into the sensor's own wire format: lidar packets (profile
/// RNG19_RFL8_SIG16_NIR16, 16 columns per packet, CRC-64 footer as firmware 3.x sends it) and
/// LEGACY IMU packets, plus a sensor metadata JSON that describes exactly the simulated unit (beam
/// tables, beam origin offset, lidar-to-sensor and IMU-to-sensor transforms). liod's Ouster driver
/// decodes the result back to the simulator's points (to float precision).

#include <cstdint>
#include <expected>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/simwire/wire_common.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::simwire {

/// Receives one UDP payload: its capture time [ns], destination port and bytes.
using PacketSink = std::function<std::expected<void, std::string>(StampNs, std::uint16_t,
                                                                  std::span<const std::uint8_t>)>;

/// Metadata of the simulated unit. `T_imu_lidar` is the simulator's extrinsic (LiDAR output frame
/// = Ouster sensor frame, in the IMU frame), so imu_to_sensor_transform = T_imu_lidar^-1.
std::expected<drivers::ouster::Metadata, std::string> ouster_metadata_for(
    const sim::LidarModel& model, const Eigen::Isometry3d& T_imu_lidar);

/// The metadata as firmware-3.x style JSON (sensor_info, config_params, lidar_data_format,
/// beam_intrinsics, lidar_intrinsics, imu_intrinsics), readable by drivers::ouster::load_metadata.
std::string ouster_metadata_json(const drivers::ouster::Metadata& meta);

/// Packetises sweeps in time order and interleaves the IMU packets by time.
class OusterWireWriter : public LostPackets {
 public:
  static std::expected<OusterWireWriter, std::string> create(const drivers::ouster::Metadata& meta,
                                                             std::vector<ImuSample> imu,
                                                             PacketSink sink);

  /// Sweep k's returns (ScanSimulator::sweep with a returns vector); sweeps must come in order.
  std::expected<void, std::string> add_sweep(const sim::ScanSimulator& lidar, std::size_t k,
                                             const std::vector<sim::RayReturn>& rays);
  /// Writes the IMU packets left after the last sweep.
  std::expected<void, std::string> finish();

  std::size_t lidar_packets() const { return lidar_packets_; }
  std::size_t imu_packets() const { return imu_packets_; }

  /// Delay between the last column's firing and the packet's capture time [ns].
  static constexpr StampNs kCaptureLatencyNs = 200'000;

 private:
  OusterWireWriter(drivers::ouster::Metadata meta, drivers::ouster::LidarPacketCodec codec,
                   std::vector<ImuSample> imu, PacketSink sink);
  std::expected<void, std::string> emit_imu_until(StampNs t_ns);
  std::expected<void, std::string> emit_packet(std::uint32_t frame_id);

  drivers::ouster::Metadata meta_;
  drivers::ouster::LidarPacketCodec codec_;
  drivers::ouster::LidarPacket packet_;
  std::vector<std::uint8_t> buffer_;
  std::vector<ImuSample> imu_;
  std::size_t next_imu_ = 0;
  PacketSink sink_;
  std::size_t lidar_packets_ = 0;
  std::size_t imu_packets_ = 0;
  // Column grid of the sweep being packetised.
  std::vector<StampNs> column_time_ns_;
  std::vector<std::uint32_t> range_mm_;
  std::vector<std::uint16_t> reflectivity_;
};

}  // namespace liod::simwire
