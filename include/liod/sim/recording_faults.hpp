#pragma once
/// @file recording_faults.hpp
/// Faults a real recording has and a clean simulation does not, applied to the simulator's
/// output streams (not to the world): lost LiDAR packets (independent or in bursts, Gilbert
/// model), LiDAR outages, IMU dropouts, an IMU delay with jitter on the host clock, and an error
/// in the configured LiDAR-IMU extrinsic. Each is seeded and reports exactly what it did, so the
/// recording's ground truth says which packets, samples and stamps were touched. Pure functions
/// and const objects: no I/O, thread-safe after construction.

#include <Eigen/Geometry>
#include <cstdint>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include "liod/types/imu_sample.hpp"
#include "liod/types/stamp.hpp"

namespace liod::sim {

/// A window of time [start, start + duration) on the true (LiDAR) clock [ns].
struct TimeWindow {
  StampNs start_ns = 0;
  StampNs duration_ns = 0;
  [[nodiscard]] StampNs end_ns() const { return start_ns + duration_ns; }
  [[nodiscard]] bool contains(StampNs t) const { return t >= start_ns && t < end_ns(); }
  /// True when [a, b) meets the window.
  [[nodiscard]] bool overlaps(StampNs a, StampNs b) const { return a < end_ns() && b > start_ns; }
};

/// Where a LiDAR's packets lie on its firing grid: packet p carries the firing groups (Ouster
/// columns, Velodyne firing sequences, Hesai columns, Livox points) [p * groups_per_packet,
/// (p + 1) * groups_per_packet), and group g fires at first_ns + round(g * group_period_ns), its
/// beams up to max_beam_offset_ns later (past the group period on a PandarXT32).
struct PacketGrid {
  StampNs first_ns = 0;
  double group_period_ns = 0.0;
  std::uint64_t groups_per_packet = 1;
  StampNs max_beam_offset_ns = 0;

  [[nodiscard]] std::uint64_t packet_of_group(std::uint64_t group) const {
    return group / groups_per_packet;
  }
  [[nodiscard]] StampNs group_time_ns(std::uint64_t group) const;
  /// [first firing group's time, next packet's first group's time).
  [[nodiscard]] StampNs packet_begin_ns(std::uint64_t packet) const;
  [[nodiscard]] StampNs packet_end_ns(std::uint64_t packet) const;
  /// Just past the packet's last firing: its last group's time + max_beam_offset_ns + 1.
  [[nodiscard]] StampNs packet_last_firing_end_ns(std::uint64_t packet) const;
};

struct PacketLossConfig {
  /// Long-run fraction of packets lost at random, 0 <= p < 1.
  double probability = 0.0;
  /// Mean length of a run of lost packets; 0: each packet lost independently (Bernoulli, mean
  /// run 1 / (1 - probability)). >= 1: a two-state Gilbert chain (every packet of the bad state
  /// lost) with P(bad -> good) = 1 / mean and P(good -> bad) = p / (mean (1 - p)), so that the
  /// stationary loss is p and runs are geometric with this mean.
  double mean_burst_packets = 0.0;
  /// Outages: every packet whose firings [packet_begin_ns, packet_last_firing_end_ns) meet a
  /// window is lost.
  std::vector<TimeWindow> outages;
  std::uint64_t seed = 1;
};

/// Why a packet was lost.
enum class PacketLossCause : std::uint8_t { kNone, kRandom, kOutage };

/// The loss decision for every packet of a recording, drawn once in packet order (so it does not
/// depend on the order sweeps are simulated in).
class PacketLoss {
 public:
  /// `packets`: how many packets the recording has (packets beyond are never lost at random).
  /// Errors name the bad value.
  static std::expected<PacketLoss, std::string> create(const PacketLossConfig& config,
                                                       const PacketGrid& grid,
                                                       std::uint64_t packets);

  [[nodiscard]] PacketLossCause cause(std::uint64_t packet) const;
  [[nodiscard]] bool lost(std::uint64_t packet) const {
    return cause(packet) != PacketLossCause::kNone;
  }
  [[nodiscard]] bool group_lost(std::uint64_t group) const {
    return lost(grid_.packet_of_group(group));
  }
  [[nodiscard]] const PacketGrid& grid() const { return grid_; }
  [[nodiscard]] const PacketLossConfig& config() const { return config_; }
  [[nodiscard]] std::uint64_t packets() const { return random_.size(); }

  /// Lost packets among [0, packets()): at random, in outages (an outage's packet also drawn
  /// lost at random counts as an outage's), the runs of consecutive lost packets and the longest.
  struct Summary {
    std::uint64_t random = 0;
    std::uint64_t outage = 0;
    std::uint64_t runs = 0;
    std::uint64_t longest_run = 0;
    [[nodiscard]] double mean_run() const {
      return runs == 0 ? 0.0 : static_cast<double>(random + outage) / static_cast<double>(runs);
    }
  };
  [[nodiscard]] Summary summary() const;

 private:
  PacketLoss(PacketLossConfig config, const PacketGrid& grid)
      : config_(std::move(config)), grid_(grid) {}
  PacketLossConfig config_;
  PacketGrid grid_;
  std::vector<bool> random_;
};

/// `samples` without those whose true time (stamp - clock_offset_ns) lies in a window; `dropped`
/// (when not null) gets the count removed per window.
std::vector<ImuSample> drop_imu_windows(std::span<const ImuSample> samples,
                                        std::span<const TimeWindow> windows,
                                        StampNs clock_offset_ns,
                                        std::vector<std::size_t>* dropped = nullptr);

/// How late each IMU sample reaches the host beyond a log's own fixed latency.
struct ImuDelayConfig {
  double delay_s = 0.0;   ///< constant part [s]
  double jitter_s = 0.0;  ///< 1-sigma of a Gaussian added per sample, clipped to +-3 sigma [s]
  std::uint64_t seed = 1;
};

struct ImuDelays {
  std::vector<StampNs> delay_ns;  ///< per sample, >= 0
  std::size_t raised = 0;         ///< samples delayed further to keep the arrival order
  double mean_s = 0.0;
  double stddev_s = 0.0;
  double min_s = 0.0;
  double max_s = 0.0;
};

/// Per-sample delays d_i = max(0, delay + clip(N(0, jitter))) for `samples` (in stamp order),
/// then raised where needed so that arrivals stamp_i + d_i never go backwards (a bus or a FIFO
/// delivers in order). Deterministic for a seed.
ImuDelays imu_host_delays(std::span<const ImuSample> samples, const ImuDelayConfig& config);

/// A rotation of exactly `angle_rad` about a seeded random axis and a translation of exactly
/// `distance_m` along a seeded random direction.
struct ExtrinsicPerturbation {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit
  double angle_rad = 0.0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  ///< unit
  double distance_m = 0.0;

  /// R' = R_err R, t' = t + distance * direction (R_err = AngleAxis(angle, axis)).
  [[nodiscard]] Eigen::Isometry3d apply(const Eigen::Isometry3d& T_imu_lidar) const;
};

ExtrinsicPerturbation draw_extrinsic_perturbation(double angle_rad, double distance_m,
                                                  std::uint64_t seed);

}  // namespace liod::sim
