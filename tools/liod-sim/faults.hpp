#pragma once
/// @file faults.hpp
/// liod-sim's recording faults (--packet-loss, --packet-loss-burst, --lidar-outage,
/// --imu-dropout, --imu-delay, --imu-jitter, --extrinsic-error): their flags, what they did to a
/// recording (sim/recording_faults.hpp) and the ground truth they leave: sim.json's "faults"
/// section, DIR/lidar_lost_packets.csv, DIR/imu_delay.csv and DIR/extrinsic_hint.set. Without any
/// of the flags nothing here changes the recording.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "liod/setup/cli.hpp"
#include "liod/sim/recording_faults.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::tools {

/// The faults asked for on the command line.
struct FaultFlags {
  bool packet_loss = false;  ///< --packet-loss or --lidar-outage given
  sim::PacketLossConfig loss;
  std::vector<sim::TimeWindow> imu_dropouts;
  bool imu_delay = false;  ///< --imu-delay or --imu-jitter given
  sim::ImuDelayConfig delay;
  bool extrinsic_error = false;
  double extrinsic_error_rad = 0.0;
  double extrinsic_error_m = 0.0;

  [[nodiscard]] bool any() const {
    return packet_loss || !imu_dropouts.empty() || imu_delay || extrinsic_error;
  }
};

/// The option names FaultFlags reads (for the Cli's list of known options).
std::vector<std::string> fault_option_names();

/// Reads the fault flags; windows start at `start_ns` + START seconds. Throws setup::CliError
/// naming the option, the value and what is allowed.
FaultFlags parse_faults(const setup::Cli& cli, std::uint64_t seed, StampNs start_ns);

/// What the faults did to one recording.
class AppliedFaults {
 public:
  /// Checks the windows against the recording [start_ns, end_ns) (CliError when one lies
  /// outside), draws the packet losses on `lidar`'s packet grid, drops the IMU samples of the
  /// dropout windows from `imu`, draws the IMU delays and the extrinsic perturbation.
  AppliedFaults(const FaultFlags& flags, const sim::ScanSimulator& lidar,
                std::span<const ImuSample> imu, StampNs clock_offset_ns, StampNs start_ns,
                StampNs end_ns, const Eigen::Isometry3d& T_imu_lidar, std::uint64_t seed);

  /// The packet losses, or null when no LiDAR packet is lost.
  [[nodiscard]] const sim::PacketLoss* packet_loss() const { return loss_ ? &*loss_ : nullptr; }
  /// The IMU samples every IMU output carries (without the dropout windows).
  [[nodiscard]] const std::vector<ImuSample>& imu() const { return imu_; }
  /// Per sample of imu(), its host delay; empty without --imu-delay / --imu-jitter.
  [[nodiscard]] std::span<const StampNs> host_delay_ns() const {
    return delays_ ? std::span<const StampNs>(delays_->delay_ns) : std::span<const StampNs>();
  }

  /// Removes from `scan` (and its `rays`, one per point in the same order) the points of lost
  /// packets, and from `labels` (when given: one per point, the same order) their labels; returns
  /// how many were removed.
  std::size_t drop_lost_points(LidarScan& scan, std::vector<sim::RayReturn>& rays,
                               std::vector<std::uint8_t>* labels = nullptr) const;
  /// Counts what drop_lost_points removed and the sweeps left empty (not written).
  void count_sweep(std::size_t lost_points, bool empty);

  /// Writes DIR/lidar_lost_packets.csv, DIR/imu_delay.csv and DIR/extrinsic_hint.set for the
  /// faults applied. `ouster_metadata`: the recording has an Ouster metadata file, whose
  /// extrinsic the hint then tells liod not to use. Throws setup::ToolFailure on a write error.
  void write_files(const std::filesystem::path& dir, bool ouster_metadata) const;
  /// sim.json's "faults" section (and its files in j["files"]); nothing without faults.
  void describe(nlohmann::json& j) const;

 private:
  FaultFlags flags_;
  StampNs start_ns_ = 0;
  std::optional<sim::PacketLoss> loss_;
  std::vector<ImuSample> imu_;
  std::size_t imu_in_ = 0;
  std::vector<std::size_t> imu_dropped_;
  std::optional<sim::ImuDelays> delays_;
  std::optional<sim::ExtrinsicPerturbation> perturbation_;
  Eigen::Isometry3d T_true_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_hint_ = Eigen::Isometry3d::Identity();
  std::size_t lost_points_ = 0;
  std::size_t empty_sweeps_ = 0;
};

}  // namespace liod::tools
