#pragma once
/// @file wire_recording.hpp
/// liod-sim's wire-format output as one object: the pcap of one sensor's packets (Ouster,
/// Velodyne, Livox or Hesai, through the writers of this library) with the side files the
/// sensor's decoder needs (Ouster metadata JSON, Velodyne calibration YAML when the unit differs
/// from the built-in table, Hesai correction CSVs), fed simulated sweeps in any order and writing
/// them in sweep order, and what the recording's sim.json says of it.
/// Not thread-safe: callers serialise add_sweep.

#include <Eigen/Geometry>
#include <cstddef>
#include <expected>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/io/pcap_writer.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/simwire/hesai_wire.hpp"
#include "liod/simwire/livox_wire.hpp"
#include "liod/simwire/ouster_wire.hpp"
#include "liod/simwire/velodyne_wire.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"

namespace liod::simwire {

/// The sensor wire formats liod-sim writes.
enum class WireFormat { kNone, kOuster, kVelodyne, kLivox, kHesai };

/// Parses "none", "ouster", "velodyne", "livox" or "hesai"; false for any other name.
bool parse_wire_format(std::string_view name, WireFormat& format);

/// Why a wire recording could not be opened. `bad_argument`: the format does not fit the
/// simulated LiDAR (a usage error); otherwise a file could not be written.
struct WireRecordingError {
  bool bad_argument = false;
  std::string message;
};

/// One recording's pcap and side files in a folder, from the sensor's address 192.168.1.10 to the
/// host's 192.168.1.1.
class WireRecording {
 public:
  /// Opens `dir`/<vendor>.pcap for `format` (not kNone) and writes its side files. `lidar` is the
  /// simulated LiDAR and must outlive the recording; `imu` the samples of a built-in IMU (Ouster,
  /// Livox); `T_imu_lidar` goes into the Ouster metadata. Held by pointer: the packet writers'
  /// callbacks refer to the recording.
  static std::expected<std::unique_ptr<WireRecording>, WireRecordingError> create(
      WireFormat format, const std::filesystem::path& dir, const sim::ScanSimulator& lidar,
      const std::vector<ImuSample>& imu, const Eigen::Isometry3d& T_imu_lidar);
  WireRecording(const WireRecording&) = delete;
  WireRecording& operator=(const WireRecording&) = delete;
  ~WireRecording();

  /// Whether add_sweep needs each sweep's ray returns (ScanSimulator::sweep's `returns`).
  [[nodiscard]] bool needs_rays() const;

  /// Sweep k's scan and ray returns, in any order: writes every sweep whose predecessors have all
  /// come. Returns the first error of the sweeps written by this call.
  std::expected<void, std::string> add_sweep(std::size_t k, LidarScan scan,
                                             std::vector<sim::RayReturn> rays);
  /// Writes what is left after the last sweep and closes the pcap.
  std::expected<void, std::string> finish();

  /// Lost LiDAR data packets (LostPackets) are not written; null: none. `loss` must outlive the
  /// recording and be set before the first sweep.
  void set_packet_loss(const sim::PacketLoss* loss);
  /// Data packets not written because they were lost.
  [[nodiscard]] std::size_t lost_packets() const;

  /// Adds the recording to sim.json: its files to j["files"], its format and counts as j["wire"].
  void describe(nlohmann::json& j) const;

 private:
  WireRecording(const std::filesystem::path& dir, const sim::ScanSimulator& lidar);
  std::expected<void, WireRecordingError> open(WireFormat format, const std::vector<ImuSample>& imu,
                                               const Eigen::Isometry3d& T_imu_lidar);
  std::expected<void, WireRecordingError> open_pcap(const std::string& name);
  std::expected<void, WireRecordingError> write_side_file(const std::string& name,
                                                          const std::string& text);
  std::expected<void, std::string> write_udp(StampNs capture_ns, std::uint16_t source_port,
                                             std::uint16_t destination_port,
                                             std::span<const std::uint8_t> bytes);

  /// A finished sweep waiting for its predecessors.
  struct PendingSweep {
    LidarScan scan;
    std::vector<sim::RayReturn> rays;
  };

  std::filesystem::path dir_;
  const sim::ScanSimulator& lidar_;
  std::optional<drivers::io::PcapWriter> pcap_;
  std::optional<OusterWireWriter> ouster_;
  std::optional<VelodyneWireWriter> velodyne_;
  std::unique_ptr<LivoxWireWriter> livox_;
  std::optional<HesaiWireWriter> hesai_;
  std::string velodyne_calibration_file_;
  std::map<std::size_t, PendingSweep> pending_;
  std::size_t next_ = 0;
  bool packet_loss_ = false;
};

}  // namespace liod::simwire
