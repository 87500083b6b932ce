#pragma once
/// @file livox_wire.hpp
/// Turns simulated Livox Mid-360 sweeps into the sensor's SDK2 wire format: cartesian
/// high-precision point packets (96 records 5 us apart on the simulator's firing grid, records
/// without a return as zero points) from port 56300 to the host's 56301, and one IMU packet per
/// simulated IMU sample from 56400 to 56401, interleaved by time (drivers/FORMATS.md §3.1-§3.5).
/// Encoding through drivers::livox::PointEncoder / encode_imu_packet; time_type 1 (PTP): the
/// packets carry the LiDAR clock. liod's Livox decoder gives the simulated points back within
/// 0.5 mm (the format's 1 mm unit) with exact stamps.
/// Not thread-safe: one writer per recording, fed in sweep order.

#include <cstdint>
#include <expected>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "liod/drivers/livox/livox.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/simwire/wire_common.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"

namespace liod::simwire {

class LivoxWireWriter : public LostPackets {
 public:
  /// Delay between a packet's last record and its capture time [ns].
  static constexpr StampNs kCaptureLatencyNs = 200'000;

  /// `lidar` must be the Mid-360 model; `imu` are the samples for the IMU packets (their stamps
  /// are written as they are).
  /// Held by pointer: the encoder's callback refers to the writer.
  static std::expected<std::unique_ptr<LivoxWireWriter>, std::string> create(
      const sim::ScanSimulator& lidar, std::vector<ImuSample> imu, UdpSink sink);
  LivoxWireWriter(const LivoxWireWriter&) = delete;
  LivoxWireWriter& operator=(const LivoxWireWriter&) = delete;

  /// Sweep k's scan (as ScanSimulator::sweep returns it); sweeps must come in order.
  std::expected<void, std::string> add_sweep(const LidarScan& scan);
  /// Writes the packet in progress and the IMU packets left.
  std::expected<void, std::string> finish();

  std::size_t point_packets() const { return point_packets_; }
  std::size_t imu_packets() const { return imu_packets_; }
  const drivers::livox::EncoderStats& encoder_stats() const { return encoder_->stats(); }

 private:
  LivoxWireWriter(std::vector<ImuSample> imu, UdpSink sink);
  std::expected<void, std::string> emit_imu_until(StampNs t_ns);
  void on_packet(drivers::Bytes packet, StampNs first_record_ns);

  std::vector<ImuSample> imu_;
  std::size_t next_imu_ = 0;
  std::uint16_t imu_udp_cnt_ = 0;
  UdpSink sink_;
  std::optional<drivers::livox::PointEncoder> encoder_;
  std::string error_;  ///< first sink error inside the encoder's callback
  std::size_t point_packets_ = 0;
  std::size_t imu_packets_ = 0;
  StampNs grid_origin_ns_ = 0;  ///< first record slot of point packet 0
};

}  // namespace liod::simwire
