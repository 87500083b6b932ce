#pragma once
/// @file pipeline_parts.hpp
/// What the live pipeline's threads share: the elements of the rings between them and one
/// counters struct per thread (written by that thread only, readable by any: atomics, relaxed
/// unless noted). pipeline.cpp wires the threads; estimator_stage.hpp and output_stage.hpp are
/// the work of the estimator and publisher threads; diagnostics.hpp turns a snapshot into
/// /diagnostics.

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "imu_source.hpp"
#include "liod/core/map_localization.hpp"
#include "liod/core/odometry.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/runtime/latency_histogram.hpp"
#include "liod/types/nav_state.hpp"
#include "liod/types/scan.hpp"
#include "liod/types/stamp.hpp"
#include "pipeline.hpp"

namespace liod::app {

/// A sweep in the LiDAR channel with the receive time of the datagram that completed it.
struct ScanSlot {
  LidarScan scan;
  HostRealNs received_ns = 0;  ///< kernel receive stamp [ns]
  HostRealNs queued_ns = 0;    ///< when the LiDAR thread put it in the channel [ns]
};

/// An IMU sample on its way to the publisher's high-rate pose, with when the IMU thread queued
/// it (CLOCK_REALTIME [ns]), for the latency breakdown.
struct FastImuRecord {
  ImuRecord record;
  HostRealNs queued_ns = 0;
};

/// Where a scan's receive -> publish time went: the host times (CLOCK_REALTIME [ns]) of its
/// stages after the receive stamp of its last datagram (Output::received_ns); 0 = unknown.
struct ScanStages {
  HostRealNs queued_ns = 0;  ///< the LiDAR thread put the sweep in the scan channel
  HostRealNs taken_ns = 0;   ///< the estimator took it (arrival order)
  /// Receive stamp of the record whose taking released the scan's bundle: the IMU sample that
  /// covered its end, or the scan itself when the IMU had covered it already.
  HostRealNs covered_ns = 0;
  HostRealNs started_ns = 0;  ///< its update started (Odometry::process)
  HostRealNs posed_ns = 0;    ///< its pose was ready (before the map insert)
};

/// Where the estimator's current run started (Odometry::initial_state()): the publisher places
/// the odom frame from it (publish::odom_origin).
struct RunStart {
  Eigen::Matrix3d R_world_imu = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_world_imu = Eigen::Vector3d::Zero();
};

/// The registered scan on its way to the publisher (the estimator's world frame; the publisher
/// moves it into odom and, for publish.cloud_body, into the base frame).
struct CloudSlot {
  std::vector<Eigen::Vector3f> points_odom_m;  ///< world frame until the publisher's move
  StampNs sensor_ns = 0;
  bool mapped = false;
  StampNs host_minus_sensor_ns = 0;
  RunStart start;
  Eigen::Matrix3d R_world_imu = Eigen::Matrix3d::Identity();  ///< the scan's end pose
  Eigen::Vector3d p_world_imu = Eigen::Vector3d::Zero();
};

/// Largest registered cloud published [points]; the buffers are reserved for it once, so that
/// publishing never allocates. Larger (unusually dense) scans are published truncated, counted.
inline constexpr std::size_t kMaxCloudPoints = 262144;

/// What the estimator hands to the publisher.
struct Output {
  /// kScan: a scan's update (also the new base of the high-rate poses); kReset: the estimator
  /// started again, the high-rate poses stop until the next kScan.
  enum class Kind : std::uint8_t { kScan, kReset };
  Kind kind = Kind::kScan;
  StampNs sensor_ns = 0;
  bool mapped = false;
  StampNs host_minus_sensor_ns = 0;
  NavState state;
  RunStart start;  ///< where the state's world frame lies
  Mat24 covariance = Mat24::Zero();
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();  ///< raw gyro (bias not subtracted)
  OdometryStatus status = OdometryStatus::kInitializing;
  double min_info_pos = 0.0;
  double min_info_rot = 0.0;
  Eigen::Vector3d weak_pos_dir = Eigen::Vector3d::UnitX();  ///< world frame (OdometryHealth)
  int remapped_pos_dims = 0;
  bool zero_velocity = false;  ///< the scan was taken as at rest (OdometryHealth)
  std::size_t map_points = 0;
  int valid_correspondences = 0;
  double total_ms = 0.0;
  /// Receive time (CLOCK_REALTIME) of the last datagram of the scan.
  HostRealNs received_ns = 0;
  ScanStages stages;  ///< the later stages' times, for the latency breakdown
};

/// A device thread that ended delivers nothing more: its watermark goes here, and a need of this
/// is no need.
inline constexpr StampNs kNoWatermarkLimit = INT64_MAX;

/// How far a device thread has delivered: every record it received (receive time) at or before
/// `delivered` is in its ring (arrival_order.hpp); `needed` is what the estimator waits for.
struct Watermark {
  std::atomic<StampNs> delivered{0};
  std::atomic<StampNs> needed{kNoWatermarkLimit};
};

/// The LiDAR thread's counters.
struct LidarThreadCounters {
  std::atomic<std::uint64_t> datagrams{0};
  std::atomic<std::uint64_t> scans_received{0};
  std::atomic<std::uint64_t> scans_dropped{0};  ///< the scan ring was full
  std::atomic<std::uint64_t> malformed{0};      ///< the stream's counters, mirrored
  std::atomic<std::uint64_t> late{0};
  std::array<std::atomic<std::uint64_t>, drivers::sensor::kDropReasonCount> drops{};
  std::atomic<std::uint64_t> kernel_drops{0};  ///< the receiver's counters, mirrored
  std::atomic<std::uint64_t> filtered_source{0};
  std::atomic<StampNs> last_packet_ns{0};  ///< steady clock
};

/// The IMU thread's counters (its source keeps its own: ImuSourceCounters).
struct ImuThreadCounters {
  std::atomic<std::uint64_t> samples{0};      ///< into the estimator's ring
  std::atomic<std::uint64_t> dropped{0};      ///< the ring was full (oldest dropped)
  std::atomic<std::uint64_t> implausible{0};  ///< ImuConditioner's count
};

/// The estimator thread's counters: LiveOdometry's, mirrored after each pass, and its own.
struct EstimatorCounters {
  std::atomic<std::uint64_t> scans_processed{0};
  /// Sums over the scans: map points deleted by free-space carving, scan points kept out of the
  /// map (mapping.carve_misses, mapping.insert_max_residual).
  std::atomic<std::uint64_t> map_points_carved{0};
  std::atomic<std::uint64_t> points_not_inserted{0};
  /// Scans taken as at rest (update.zero_velocity).
  std::atomic<std::uint64_t> scans_zero_velocity{0};
  std::array<std::atomic<std::uint64_t>, 5> status_counts{};
  std::atomic<const char*> last_skip_reason{""};
  std::atomic<int> status{0};
  std::atomic<bool> initialized{false};  ///< Odometry::initialized(), for STATUS
  std::atomic<std::uint64_t> imu_gaps{0};
  std::atomic<StampNs> last_imu_gap_ns{0};
  std::atomic<std::uint64_t> lidar_gaps{0};
  std::atomic<StampNs> last_lidar_gap_ns{0};
  std::atomic<std::uint64_t> lidar_gaps_bridged{0};
  std::atomic<std::uint64_t> clock_jumps{0};
  std::atomic<std::uint64_t> sync_imu_late{0};
  std::atomic<std::uint64_t> sync_no_imu{0};
  std::atomic<std::uint64_t> sync_out_of_order{0};
  std::atomic<std::uint64_t> sync_queue{0};
  std::atomic<StampNs> imu_lag_ns{0};
  std::atomic<int> imu_mode{0};  ///< ImuMode of the last processed scan
  std::array<std::atomic<StampNs>, kImuModes> imu_mode_ns{};
  std::atomic<std::uint64_t> imu_fallbacks{0};
  std::atomic<std::uint64_t> lost{0};
  std::atomic<std::uint64_t> imu_returns{0};
  std::atomic<std::uint64_t> sync_lidar_only{0};
  std::atomic<std::uint64_t> resets{0};           ///< release: the reason is set before it
  std::atomic<std::uint64_t> outputs_dropped{0};  ///< the output ring was full (oldest)
  std::atomic<std::uint64_t> clouds_dropped{0};   ///< the publisher held both cloud buffers
  std::atomic<std::uint64_t> clouds_truncated{0};
  std::atomic<std::uint64_t> out_of_arrival_order{0};  ///< heads taken past the wait budget
  std::atomic<StampNs> last_progress_ns{0};            ///< steady clock of the last scan
  std::atomic<StampNs> pass_ns{0};                     ///< end of the last pass (release)

  /// On a prior map: the localisation (map_localization.hpp) after the last scan, and the pose
  /// requests (/initialpose) taken and refused.
  struct Localization {
    LocalizationState state = LocalizationState::kOff;
    LocalizationCounters counters;
    std::uint64_t requests_taken = 0;
    std::uint64_t requests_refused = 0;
    const char* last_refusal = "";  ///< static text
  };
  void set_localization(const Localization& l) {
    const std::lock_guard lock(reset_mutex_);
    localization_ = l;
  }
  [[nodiscard]] Localization localization() const {
    const std::lock_guard lock(reset_mutex_);
    return localization_;
  }

  void set_reset_reason(std::string_view reason) {
    const std::lock_guard lock(reset_mutex_);
    reset_reason_.assign(reason);
  }
  [[nodiscard]] std::string reset_reason() const {
    const std::lock_guard lock(reset_mutex_);
    return reset_reason_;
  }

 private:
  mutable std::mutex reset_mutex_;  // also the localisation's
  std::string reset_reason_;
  Localization localization_;
};

/// The publisher thread's counters.
struct PublisherCounters {
  std::atomic<std::uint64_t> odometry_published{0};
  std::atomic<std::uint64_t> imu_rate_published{0};
  std::atomic<std::uint64_t> imu_rate_paused{0};  ///< ImuRatePoses::overflows
  std::atomic<std::uint64_t> stamps_unmapped{0};  ///< outputs withheld: no host stamp
  std::atomic<std::uint64_t> clouds_published{0};
  runtime::LatencyHistogram scan_latency;  ///< receive -> odometry written
  runtime::LatencyHistogram imu_latency;   ///< receive -> high-rate pose written
  /// The same latencies stage by stage (LatencyBreakdown in pipeline.hpp says what each is).
  std::array<runtime::LatencyHistogram, kScanLatencyStages> scan_stages;
  std::array<runtime::LatencyHistogram, kImuLatencyStages> imu_stages;
  runtime::LatencyHistogram imu_cover;  ///< ScanStages::covered_ns - received_ns
  /// How long each supervision pass (logs, sd_notify, STATUS, /diagnostics) held the publisher
  /// thread: an output arriving meanwhile waits for it.
  runtime::LatencyHistogram housekeeping;

  /// A scan's odometry written at `written_ns`: its stages into the histograms.
  void add_scan_stages(const Output& o, HostRealNs written_ns);
};

/// Every thread's counters in one snapshot.
PipelineSnapshot read_counters(const LidarThreadCounters& lidar, const ImuThreadCounters& imu,
                               const ImuSourceCounters& source, const EstimatorCounters& estimator,
                               const PublisherCounters& publisher);
/// The publisher's latency histograms by stage.
LatencyBreakdown read_breakdown(const PublisherCounters& publisher);

}  // namespace liod::app
