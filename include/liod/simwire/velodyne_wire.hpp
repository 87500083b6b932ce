#pragma once
/// @file velodyne_wire.hpp
/// Turns simulated Velodyne sweeps (VLP-16, VLP-32C, HDL-32E) into the sensor's wire format:
/// 1206-byte data packets (strongest return, 12 blocks with the block azimuth of their first
/// firing, distances in the calibration's unit, "microseconds past the hour" time stamp of the
/// first firing, return-mode and product bytes) and 512-byte position packets (PPS locked and a
/// GPRMC sentence of the last whole UTC second), drivers/FORMATS.md §1.2 - §1.8.
///
/// Packets follow the simulator's global firing grid: packet p holds firing groups
/// [p * G, (p + 1) * G) with G = 24 for the VLP-16 (two firing sequences per block) and G = 12
/// for the VLP-32C and HDL-32E; the simulator's firing order within a group is the sensor's
/// data-slot order (lidar_model.cpp), so slot j of a block is beam j of the group. Firings
/// without a return are zero distances. liod's Velodyne decoder gives the simulated points back
/// with the range exact up to the distance unit, the azimuth within 0.01 deg (the wire's azimuth
/// unit, block azimuths rounded and interpolated by firing time) and stamps within 0.5 us (the
/// packet stamp's unit).
/// Not thread-safe: one writer per recording, fed in sweep order.

#include <cstdint>
#include <expected>
#include <string>
#include <vector>

#include "liod/drivers/velodyne/velodyne.hpp"
#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/simwire/wire_common.hpp"

namespace liod::simwire {

/// The decoder model of a simulator model (VLP-16, VLP-32C, HDL-32E); an error otherwise.
std::expected<drivers::velodyne::Model, std::string> velodyne_model_for(
    const sim::LidarModel& model);

/// The calibration that describes the simulated unit: vertical angles and rot_correction from the
/// beams (rot_correction = the beam's counter-clockwise azimuth offset), no distance or offset
/// corrections, the distance unit of the built-in calibration of the model (the sensor's own:
/// 4 mm for the VLP-32C, 2 mm otherwise).
drivers::velodyne::Calibration velodyne_calibration_for(const sim::LidarModel& model,
                                                        drivers::velodyne::Model velodyne);

/// True when `a` and `b` differ in laser count, distance unit or any laser's angles / corrections
/// (beyond 1e-9 rad / m): then a decoder needs the calibration file instead of its built-in table.
bool calibration_differs(const drivers::velodyne::Calibration& a,
                         const drivers::velodyne::Calibration& b);

/// The calibration as a ros-drivers YAML text (lasers: laser_id, rot_correction, vert_correction,
/// dist_correction, dist_correction_x/y, vert/horiz_offset_correction, focal_distance/slope in
/// rad and m; num_lasers; distance_resolution), readable by
/// drivers::velodyne::parse_calibration_yaml.
std::string velodyne_calibration_yaml(const drivers::velodyne::Calibration& calibration);

class VelodyneWireWriter : public LostPackets {
 public:
  /// UDP ports (drivers/FORMATS.md §1.1); the sensor sends from and to the same port.
  static constexpr std::uint16_t kDataPort = 2368;
  static constexpr std::uint16_t kPositionPort = 8308;
  /// Delay between a packet's last firing and its capture time [ns].
  static constexpr StampNs kCaptureLatencyNs = 200'000;
  /// One position packet after every this many data packets (~1 in 14, drivers/FORMATS.md §1.1).
  static constexpr std::size_t kDataPacketsPerPosition = 14;

  /// `lidar` must be a Velodyne model and outlive the writer.
  static std::expected<VelodyneWireWriter, std::string> create(const sim::ScanSimulator& lidar,
                                                               UdpSink sink);

  /// Sweep k's returns (ScanSimulator::sweep with a returns vector); sweeps must come in order.
  /// Writes every packet whose firings all lie before the next sweep.
  std::expected<void, std::string> add_sweep(std::size_t k,
                                             const std::vector<sim::RayReturn>& rays);
  /// Writes the packet in progress (firings after the last sweep carry no return).
  std::expected<void, std::string> finish();

  std::size_t data_packets() const { return data_packets_; }
  std::size_t position_packets() const { return position_packets_; }
  /// Returns whose range did not fit the 16-bit distance field (written as no return).
  std::size_t clamped_returns() const { return clamped_; }
  const drivers::velodyne::Calibration& calibration() const { return calibration_; }
  drivers::velodyne::Model model() const { return model_; }

 private:
  VelodyneWireWriter(const sim::ScanSimulator& lidar, drivers::velodyne::Model model,
                     drivers::velodyne::Calibration calibration, UdpSink sink);
  /// Writes packet `packet_` and clears the slot buffer for the next one.
  std::expected<void, std::string> emit_packet();
  std::expected<void, std::string> emit_position(StampNs t_ns);
  StampNs group_time_ns(std::uint64_t group) const;

  const sim::ScanSimulator* lidar_;
  drivers::velodyne::Model model_;
  drivers::velodyne::Calibration calibration_;
  UdpSink sink_;
  std::uint64_t groups_per_block_ = 1;
  std::uint64_t groups_per_packet_ = 12;
  std::uint64_t packet_ = 0;  ///< index of the packet being filled
  std::vector<std::uint8_t> bytes_;
  std::vector<std::uint8_t> position_bytes_;
  std::size_t data_packets_ = 0;
  std::size_t position_packets_ = 0;
  std::size_t clamped_ = 0;
};

}  // namespace liod::simwire
