#include "liod/core/scan_imu_sync.hpp"

#include <algorithm>
#include <utility>

namespace liod {

ScanImuSynchronizer::ScanImuSynchronizer(SyncConfig config)
    : config_(config),
      offset_ns_(from_seconds(config.time_offset_s)),
      max_gap_ns_(from_seconds(config.max_imu_gap_s)),
      max_wait_ns_(from_seconds(config.max_wait_s)) {}

void ScanImuSynchronizer::push_imu(const ImuSample& sample) {
  ++counters_.imu_received;
  if (have_imu_ && sample.stamp_ns <= last_imu_stamp_) {
    ++counters_.imu_out_of_order;
    return;
  }
  if (have_imu_ && sample.stamp_ns - last_imu_stamp_ > max_gap_ns_) ++counters_.imu_gaps;
  have_imu_ = true;
  last_imu_stamp_ = sample.stamp_ns;
  lidar_at_last_imu_ = newest_scan_end_;
  imu_.push_back(sample);
}

void ScanImuSynchronizer::push_scan(LidarScan&& scan) {
  ++counters_.scans_received;
  const StampNs prev_end = scans_.empty() ? last_scan_end_ : scans_.back().end_ns;
  if (scan.start_ns < prev_end || scan.end_ns < scan.start_ns) {
    ++counters_.scans_out_of_order;
    scan.points.clear();
    return;
  }
  if (scans_.size() >= config_.max_pending_scans) {
    ++counters_.scans_dropped_waiting;
    keep_spare(std::move(scans_.front().points));
    scans_.erase(scans_.begin());
  }
  newest_scan_end_ = scan.end_ns;
  scans_.push_back(std::move(scan));
  scan.points.clear();
  // Sweeps the IMU has not reached within the latency budget are given up, oldest first (the
  // newest is kept: the IMU may reach it; a later sweep decides). An IMU that delivers late is
  // not a failed IMU: the LiDAR-only release does not take these.
  while (max_wait_ns_ > 0 && scans_.size() > 1 &&
         newest_scan_end_ - scans_.front().end_ns > max_wait_ns_ &&
         (!have_imu_ || to_lidar_clock(last_imu_stamp_) < scans_.front().end_ns)) {
    ++counters_.scans_given_up_imu_late;
    last_scan_end_ = scans_.front().end_ns;
    keep_spare(std::move(scans_.front().points));
    scans_.erase(scans_.begin());
  }
}

StampNs ScanImuSynchronizer::imu_lag_ns() const {
  if (!have_imu_ || newest_scan_end_ == INT64_MIN) return 0;
  return std::max<StampNs>(0, newest_scan_end_ - to_lidar_clock(last_imu_stamp_));
}

bool ScanImuSynchronizer::pop(ScanBundle& out) {
  while (!scans_.empty()) {
    LidarScan& scan = scans_.front();
    const bool lidar_only = config_.lidar_only_after_ns > 0;
    if (!have_imu_ || to_lidar_clock(last_imu_stamp_) < scan.end_ns) {
      if (!lidar_only || !imu_given_up_for(scan)) return false;
      release_lidar_only(out);
      return true;
    }
    // First sample at or before the scan start, and first at or after its end.
    const auto after_start = std::upper_bound(
        imu_.begin(), imu_.end(), scan.start_ns,
        [&](StampNs t, const ImuSample& s) { return t < to_lidar_clock(s.stamp_ns); });
    if (after_start == imu_.begin() && lidar_only) {
      release_lidar_only(out);  // the IMU (re)started during the sweep
      return true;
    }
    if (after_start == imu_.begin()) {
      // No IMU sample covers the start of this scan: it cannot be deskewed. Drop it.
      ++counters_.scans_without_imu;
      last_scan_end_ = scan.end_ns;
      keep_spare(std::move(scan.points));
      scans_.erase(scans_.begin());
      continue;
    }
    const auto first = after_start - 1;
    const auto end_it = std::lower_bound(
        imu_.begin(), imu_.end(), scan.end_ns,
        [&](const ImuSample& s, StampNs t) { return to_lidar_clock(s.stamp_ns) < t; });
    out.imu.assign(first, end_it + 1);
    out.imu_gap = false;
    out.lidar_only = false;
    for (std::size_t i = 1; i < out.imu.size(); ++i) {
      if (out.imu[i].stamp_ns - out.imu[i - 1].stamp_ns > max_gap_ns_) out.imu_gap = true;
    }
    hand_out_front(out);
    return true;
  }
  return false;
}

/// The front sweep out without IMU; the IMU samples before its end are no longer needed.
void ScanImuSynchronizer::release_lidar_only(ScanBundle& out) {
  out.imu.clear();
  out.imu_gap = false;
  out.lidar_only = true;
  hand_out_front(out);
  ++counters_.scans_lidar_only;
}

/// The front sweep's points into `out` (its old buffer kept for reuse), the sweep released and
/// the IMU samples before its end trimmed.
void ScanImuSynchronizer::hand_out_front(ScanBundle& out) {
  LidarScan& scan = scans_.front();
  std::swap(out.scan.points, scan.points);
  out.scan.start_ns = scan.start_ns;
  out.scan.end_ns = scan.end_ns;
  last_scan_end_ = scan.end_ns;
  keep_spare(std::move(scan.points));
  scans_.erase(scans_.begin());
  trim_imu();
  ++counters_.bundles;
}

/// Keeps the last sample at or before the last released scan's end: the next bundle starts
/// from it.
void ScanImuSynchronizer::trim_imu() {
  const auto keep = std::upper_bound(
      imu_.begin(), imu_.end(), last_scan_end_,
      [&](StampNs t, const ImuSample& s) { return t < to_lidar_clock(s.stamp_ns); });
  if (keep != imu_.begin()) imu_.erase(imu_.begin(), keep - 1);
}

bool ScanImuSynchronizer::imu_given_up_for(const LidarScan& scan) const {
  // Silent: no sample while the LiDAR advanced lidar_only_after_ns (before any sample, counted
  // from the sweep's end).
  const StampNs silent_since = lidar_at_last_imu_ == INT64_MIN ? scan.end_ns : lidar_at_last_imu_;
  return newest_scan_end_ - silent_since >= config_.lidar_only_after_ns;
}

void ScanImuSynchronizer::restart_imu() {
  imu_.clear();
}

void ScanImuSynchronizer::keep_spare(std::vector<LidarPoint>&& buffer) {
  if (spare_.size() >= config_.max_pending_scans + 1) return;  // bounded: let it go
  buffer.clear();
  spare_.push_back(std::move(buffer));
}

bool ScanImuSynchronizer::recycle(std::vector<LidarPoint>& buffer) {
  if (spare_.empty()) return false;
  std::swap(buffer, spare_.back());
  spare_.pop_back();
  buffer.clear();
  return true;
}

void ScanImuSynchronizer::reset() {
  imu_.clear();
  for (LidarScan& s : scans_) keep_spare(std::move(s.points));
  scans_.clear();
  have_imu_ = false;
  last_scan_end_ = INT64_MIN;
  newest_scan_end_ = INT64_MIN;
  lidar_at_last_imu_ = INT64_MIN;
}

}  // namespace liod
