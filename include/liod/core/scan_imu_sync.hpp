#pragma once
/// @file scan_imu_sync.hpp
/// Pairs LiDAR sweeps with the IMU samples that cover them: a sweep is released as soon as IMU data
/// reaches past its end. Pure logic, no threads or clocks: the daemon's estimator thread and
/// liod-replay feed it the same way. Bad input is counted, never passed on with a wrong stamp.

#include <cstdint>
#include <vector>

#include "liod/core/scan_bundle.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

struct SyncConfig {
  double time_offset_s = 0.0;   ///< LiDAR clock minus IMU clock [s]
  double max_imu_gap_s = 0.05;  ///< larger steps between IMU samples are reported as gaps [s]
  /// Latency budget [s, sensor time]: a sweep still waiting for IMU data when the newest sweep
  /// ends this much later is given up (counted as scans_given_up_imu_late). An IMU stream that
  /// lags the LiDAR by less than this costs latency, not scans. 0 = no bound but the count.
  double max_wait_s = 1.0;
  /// Sweeps waiting for IMU at most (memory bound); the oldest is dropped beyond, counted as
  /// scans_dropped_waiting. Make it hold max_wait_s of sweeps at the fastest sweep rate.
  std::size_t max_pending_scans = 24;
  /// LiDAR-only release [ns, LiDAR clock]: a sweep the IMU has not reached goes out without IMU
  /// (ScanBundle::lidar_only) instead of waiting or being dropped once the IMU is silent (no
  /// sample pushed while the LiDAR advanced this much), or when the sweep has no IMU sample at or
  /// before its start. An IMU that still delivers, however late, is not silent: it costs latency
  /// within max_wait_s and given-up sweeps beyond, as without the fallback. 0 = never.
  StampNs lidar_only_after_ns = 0;
};

struct SyncCounters {
  std::uint64_t imu_received = 0;
  std::uint64_t imu_out_of_order = 0;  ///< stamp not after the previous one: dropped
  std::uint64_t imu_gaps = 0;          ///< steps larger than max_imu_gap_s
  std::uint64_t scans_received = 0;
  std::uint64_t scans_out_of_order = 0;       ///< start before the previous scan's end: dropped
  std::uint64_t scans_dropped_waiting = 0;    ///< dropped because too many waited for IMU
  std::uint64_t scans_given_up_imu_late = 0;  ///< waited longer than max_wait_s for IMU data
  std::uint64_t scans_without_imu = 0;        ///< released with no IMU before their start: dropped
  std::uint64_t scans_lidar_only = 0;         ///< released without IMU (lidar_only_after_ns)
  std::uint64_t bundles = 0;
};

/// Not thread-safe: one producer-side owner (the estimator thread) calls everything.
class ScanImuSynchronizer {
 public:
  explicit ScanImuSynchronizer(SyncConfig config = {});

  void push_imu(const ImuSample& sample);
  /// Takes the scan's points by move (the caller's vector is left empty).
  void push_scan(LidarScan&& scan);

  /// Fills `out` with the next complete bundle and returns true, or returns false when the next
  /// scan still waits for IMU data (or, with lidar_only_after_ns, a bundle without IMU). `out`'s
  /// buffers are reused (no allocation in steady state).
  bool pop(ScanBundle& out);

  /// Hands back a point buffer that a released bundle no longer needs (cleared, capacity kept),
  /// so a producer can fill its next sweep without allocating. False when none is spare.
  bool recycle(std::vector<LidarPoint>& buffer);

  /// The time offset a sweep is paired with from now on (LiDAR clock minus IMU clock [s]): the
  /// estimator's current estimate when it estimates the offset online, so that a bundle's IMU
  /// samples reach the sweep's end on the IMU clock as the estimator will propagate to it.
  void set_time_offset(double time_offset_s) { offset_ns_ = from_seconds(time_offset_s); }

  /// Forget everything queued (e.g. after a clock jump); counters are kept.
  void reset();
  /// Forget the queued IMU samples (the IMU stream starts again after an outage: no bundle
  /// spans the outage); sweeps stay queued, counters are kept.
  void restart_imu();

  const SyncCounters& counters() const { return counters_; }
  std::size_t pending_scans() const { return scans_.size(); }
  /// How far the IMU data lags the LiDAR data [ns, LiDAR clock]: the newest sweep's end minus
  /// the newest IMU sample (0 when the IMU is ahead or either is missing).
  StampNs imu_lag_ns() const;

 private:
  StampNs to_lidar_clock(StampNs imu_stamp) const { return imu_stamp + offset_ns_; }
  void keep_spare(std::vector<LidarPoint>&& buffer);
  void release_lidar_only(ScanBundle& out);
  void hand_out_front(ScanBundle& out);
  /// With the LiDAR-only release: the IMU has been silent long enough to send `scan` without.
  [[nodiscard]] bool imu_given_up_for(const LidarScan& scan) const;
  void trim_imu();

  SyncConfig config_;
  StampNs offset_ns_ = 0;
  StampNs max_gap_ns_ = 0;
  StampNs max_wait_ns_ = 0;
  StampNs newest_scan_end_ = INT64_MIN;
  /// newest_scan_end_ when the last IMU sample was pushed (how long the IMU has been silent).
  StampNs lidar_at_last_imu_ = INT64_MIN;
  std::vector<ImuSample> imu_;                  // time-ordered, oldest first
  std::vector<LidarScan> scans_;                // waiting for IMU, oldest first
  std::vector<std::vector<LidarPoint>> spare_;  // point buffers for recycle()
  StampNs last_scan_end_ = INT64_MIN;
  bool have_imu_ = false;
  StampNs last_imu_stamp_ = 0;
  SyncCounters counters_;
};

}  // namespace liod
