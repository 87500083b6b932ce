#pragma once
/// @file live_odometry.hpp
/// The estimator as a live stream drives it: Odometry behind the scan/IMU synchronizer, with the
/// policy that makes it survive real streams. Fed timestamped records in arrival order (an IMU
/// sample, a LiDAR sweep, each with the host time it was received), it
///  - checks the continuity of each stream: a sensor clock that jumps back (by more than
///    clock_jump_ns) or ahead (ArrivalOffsetTracker: a datum earlier than any delay allows), an
///    LiDAR gap longer than lidar_gap_ns, and (without the IMU fallback, or before the estimator
///    is initialised) an IMU gap longer than imu_gap_ns: each re-initialises (odometry and
///    synchronizer reset, counted, the reason named);
///  - with the IMU fallback (imu_fallback): when the IMU stops (no sample covers a sweep once the
///    LiDAR is imu_timeout_ns ahead) the sweeps go on as LiDAR-only odometry against the same map;
///    a step between IMU samples longer than imu_timeout_ns starts the IMU stream afresh, and the
///    first sweep the new samples cover is tightly coupled again (no reset). Implausible samples
///    (plausible_imu) are dropped and counted, so an IMU that turns implausible reads as one that
///    stopped;
///  - bridges a shorter LiDAR gap (more than lidar_gap_min_ns) with an empty sweep over it, which
///    the synchronizer pairs with the gap's IMU samples and Odometry only propagates through;
///  - processes every bundle the synchronizer releases and counts what came of it.
/// The daemon's estimator thread and liod-replay feed the same object, so a recording replays to
/// the same resets and counters as the live stream gave.
///
/// Time: only from the inputs (sensor stamps, and receive times for the clock-jump-ahead test;
/// a receive time of 0 means unknown and never tells a jump). Odometry's stage timings use the
/// clock it was created with.
/// Allocation: none in steady state; a reset and the first bridging sweeps may allocate, inside
/// LiveOdometrySink::on_rare_event_begin / end.
/// Thread-safety: not thread-safe; one owner calls everything, and the sink runs on its thread.

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <utility>

#include "liod/core/arrival_offset.hpp"
#include "liod/core/map_localization.hpp"
#include "liod/core/odometry.hpp"
#include "liod/core/scan_bundle.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

struct LiveOdometryConfig {
  SyncConfig sync;
  /// A longer step between IMU samples is an IMU gap: the state cannot be propagated across it
  /// (runtime.imu_gap) [ns].
  StampNs imu_gap_ns = 500'000'000;
  /// A LiDAR gap longer than this re-initialises (IMU-only propagation drifts), a shorter one is
  /// bridged (runtime.lidar_gap) [ns].
  StampNs lidar_gap_ns = 3 * kNsPerSecond;
  /// More sensor time than this between a sweep's end and the next one's start is a LiDAR gap (a
  /// lost sweep or two at 10-20 Hz is not; the synchronizer handles those) [ns].
  StampNs lidar_gap_min_ns = 250'000'000;
  /// A sensor clock running backwards by more than this (reboot, PTP step), or arriving this much
  /// earlier than any delay allows, jumped: the state cannot be trusted across it [ns].
  StampNs clock_jump_ns = kNsPerSecond;
  /// IMU failure fallback (runtime.imu_fallback): when the IMU stops, the sweeps go on as
  /// LiDAR-only odometry (constant-velocity prediction, same map) instead of waiting for it and
  /// re-initialising after an IMU gap; tight coupling resumes without a reset when it is back.
  bool imu_fallback = true;
  /// With the fallback: a sweep the IMU has not reached once the LiDAR is this much further
  /// (sensor time) goes on LiDAR-only, and a longer step between IMU samples starts the IMU
  /// stream afresh (runtime.imu_timeout) [ns].
  StampNs imu_timeout_ns = 200'000'000;
  /// Lost: when every scan over this much sensor time is skipped for too few correspondences
  /// with the map (OdometryHealth::no_map_match), the estimator re-initialises instead of
  /// skipping for ever (runtime.lost_timeout) [ns]; 0: never.
  StampNs lost_timeout_ns = kNsPerSecond;
  /// On a prior map (mapping.mode localization / mapping_on_prior, mapping.relocalize): where
  /// the estimate is on the map, found again when lost (map_localization.hpp). While it is on,
  /// it replaces lost_timeout_ns's re-initialisation.
  LocalizationConfig localization;
};

/// Decoded IMU readings beyond these are corrupt data, not measurements: twice the range of the
/// MEMS IMUs liod reads (+-16 g, +-2000 deg/s).
inline constexpr double kMaxPlausibleAccel_mps2 = 32.0 * 9.80665;
inline constexpr double kMaxPlausibleGyro_radps = 4000.0 * 3.14159265358979323846 / 180.0;

/// False for a reading that is no measurement (not finite, or beyond the bounds above): callers
/// drop it before it reaches the estimator or the high-rate poses.
bool plausible_imu(const ImuSample& sample);

/// What every IMU sample of every source goes through before the estimator and the high-rate
/// poses (the daemon's IMU thread, liod-replay's input loop): implausible readings dropped
/// (counted), then imu.rotation applied (the device's axes into liod's IMU frame).
/// No allocation; one owner.
class ImuConditioner {
 public:
  /// R_imu_device (imu.rotation): identity leaves the axes as they are.
  explicit ImuConditioner(const Eigen::Matrix3d& R_imu_device = Eigen::Matrix3d::Identity())
      : R_imu_device_(R_imu_device), remap_(!R_imu_device.isIdentity(0.0)) {}
  /// False for an implausible reading (counted, to be dropped); else remaps `sample` in place.
  bool condition(ImuSample& sample) {
    if (!plausible_imu(sample)) {
      ++implausible_;
      return false;
    }
    if (remap_) {
      sample.accel_mps2 = R_imu_device_ * sample.accel_mps2;
      sample.gyro_radps = R_imu_device_ * sample.gyro_radps;
    }
    return true;
  }
  [[nodiscard]] std::uint64_t implausible() const { return implausible_; }

 private:
  Eigen::Matrix3d R_imu_device_;
  bool remap_;
  std::uint64_t implausible_ = 0;
};

/// What LiveOdometry counted since it was created (reset() of the estimator keeps them).
struct LiveCounters {
  std::uint64_t imu_samples = 0;      ///< samples pushed
  std::uint64_t scans = 0;            ///< sweeps pushed
  std::uint64_t scans_processed = 0;  ///< bundles processed by Odometry (bridging sweeps not)
  /// Per OdometryStatus of the processed bundles, indexed by its value.
  std::array<std::uint64_t, 5> status_counts{};
  OdometryStatus last_status = OdometryStatus::kInitializing;
  const char* last_skip_reason = "";  ///< of the last skipped scan (static text)
  std::uint64_t resets = 0;
  std::uint64_t imu_gaps = 0;
  StampNs last_imu_gap_ns = 0;
  std::uint64_t lidar_gaps = 0;  ///< bridged or re-initialised
  StampNs last_lidar_gap_ns = 0;
  std::uint64_t lidar_gaps_bridged = 0;  ///< bridging sweeps propagated through
  std::uint64_t clock_jumps = 0;         ///< either stream, either direction
  SyncCounters sync;                     ///< the synchronizer's (sweeps given up, out of order)
  StampNs imu_lag_ns = 0;                ///< ScanImuSynchronizer::imu_lag_ns after the last call
  /// How the last processed scan used the IMU (tight, LiDAR-only, IMU saturated).
  ImuMode imu_mode = ImuMode::kTight;
  /// Sensor time spent per ImuMode (each processed scan's span since the previous one) [ns].
  std::array<StampNs, kImuModes> imu_mode_ns{};
  std::array<std::uint64_t, kImuModes> imu_mode_scans{};  ///< processed scans per ImuMode
  std::uint64_t imu_fallbacks = 0;                        ///< switches from IMU use to LiDAR-only
  std::uint64_t imu_returns = 0;      ///< switches from LiDAR-only back to IMU use
  std::uint64_t imu_restarts = 0;     ///< IMU streams started afresh after an outage
  std::uint64_t imu_implausible = 0;  ///< samples dropped here as no measurement (plausible_imu)
  std::uint64_t lost = 0;  ///< re-initialisations after lost_timeout_ns without a map match
  /// On a prior map: the localisation state and what its relocalisations gave.
  LocalizationState localization_state = LocalizationState::kOff;
  LocalizationCounters localization;
};

/// Receives LiveOdometry's outputs, on the caller's thread, during its calls.
class LiveOdometrySink {
 public:
  virtual ~LiveOdometrySink() = default;
  /// A scan's pose as soon as its update is done, before the map insert (EarlyPoseSink);
  /// received_ns is the receive time pushed with the sweep (0 if unknown).
  virtual void on_pose(const OdometryResult& early, HostRealNs received_ns) = 0;
  /// A bundle's processing is done (every processed scan, skipped or initialising ones too; not
  /// the bridging sweeps). The counters already include it.
  virtual void on_scan(const OdometryResult& result) = 0;
  /// The estimator started again (state, map and synchronizer forgotten): reason is e.g. "IMU gap
  /// of 2.01 s"; valid during the call (LiveOdometry::last_reset_reason keeps it). The
  /// counters already include it.
  virtual void on_reset(std::string_view reason) = 0;
  /// Bracket the rare events during which LiveOdometry may allocate (a reset, a bridging
  /// sweep); they nest. The daemon marks them as housekeeping for its allocation check.
  virtual void on_rare_event_begin() {}
  virtual void on_rare_event_end() {}
};

class LiveOdometry {
 public:
  /// `odometry` is created by the caller (its config and stage-timing clock).
  LiveOdometry(const LiveOdometryConfig& config, Odometry odometry);

  /// An IMU sample (IMU clock, liod's IMU frame) and when the host received it (any host clock,
  /// the same for every record of this stream; 0 = unknown); then processes every bundle the
  /// synchronizer releases (a sweep waiting for this sample). The result depends only on the
  /// sequence of pushes: feed the two streams in one order (arrival_order.hpp).
  void push_imu(const ImuSample& sample, HostRealNs received_ns, LiveOdometrySink& sink);

  /// A sweep (LiDAR clock) and when the host received its last datagram (0 = unknown); then
  /// processes every bundle released. The points are taken: `scan.points` is handed back empty,
  /// with the capacity of a buffer the synchronizer no longer needs when it has one (so the
  /// producer fills its next sweep without allocating).
  void push_scan(LidarScan& scan, HostRealNs received_ns, LiveOdometrySink& sink);

  /// Processes every bundle the synchronizer releases (the pushes do so already; a no-op then).
  void process_ready(LiveOdometrySink& sink);

  /// A pose guess on the prior map (an operator's /initialpose): the next scan relocalises
  /// around it (with relocalisation off: the state is moved there, Odometry::set_initial_pose).
  void request_pose(const RelocalizationGuess& guess);

  [[nodiscard]] const LiveCounters& counters() const { return counters_; }
  /// The reason of the last reset ("" before any).
  [[nodiscard]] std::string_view last_reset_reason() const {
    return {reason_.data(), reason_length_};
  }
  [[nodiscard]] const Odometry& odometry() const { return odometry_; }
  /// The estimator itself, for map upkeep between scans (a prior map's tiles, prior_map.hpp):
  /// from a sink's on_scan or between pushes, never from inside Odometry::process.
  [[nodiscard]] Odometry& odometry() { return odometry_; }

 private:
  class EarlySink;

  void check_imu_continuity(const ImuSample& sample, StampNs received_ns, LiveOdometrySink& sink);
  void check_scan_continuity(const LidarScan& scan, StampNs received_ns, LiveOdometrySink& sink);
  /// reason: "<what><amount> s", and " (<limit_key> <limit> s)" with a limit_key.
  void reinitialise(const char* what, StampNs amount_ns, LiveOdometrySink& sink,
                    const char* limit_key = nullptr, StampNs limit_ns = 0);
  void process(const ScanBundle& bundle, LiveOdometrySink& sink);
  void count_imu_mode(const OdometryResult& r);
  void check_lost(const ScanBundle& bundle, const OdometryResult& r, LiveOdometrySink& sink);
  void update_sync_counters();

  /// Scans whose receive time is remembered until their update is done.
  static constexpr std::size_t kArrivalSlots = 16;
  /// No bridging sweep is waiting in the synchronizer.
  static constexpr StampNs kNoBridge = INT64_MIN;

  LiveOdometryConfig config_;
  Odometry odometry_;
  ScanImuSynchronizer sync_;
  MapLocalization localization_;
  ScanBundle bundle_;
  LiveCounters counters_;
  StampNs last_scan_end_ns_ = 0;
  ImuSample imu_reference_;  // the last sample, for the continuity check
  bool have_imu_reference_ = false;
  StampNs bridge_end_ns_ = kNoBridge;  // end of the bridging sweep in the synchronizer
  StampNs lost_since_ns_ = 0;  // start of the first of consecutive no_map_match scans, 0: none
  StampNs last_processed_end_ns_ = 0;   // of the last processed scan, for the time per mode
  ArrivalOffsetTracker lidar_arrival_;  // sweep end vs. its arrival
  ArrivalOffsetTracker imu_arrival_;    // sample stamp vs. its arrival
  std::array<std::pair<StampNs, StampNs>, kArrivalSlots> arrivals_{};  // scan end -> received
  std::size_t arrival_next_ = 0;
  std::array<char, 128> reason_{};
  std::size_t reason_length_ = 0;
};

}  // namespace liod
