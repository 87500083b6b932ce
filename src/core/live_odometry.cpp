#include "liod/core/live_odometry.hpp"

#include <algorithm>
#include <cstdio>
#include <utility>

namespace liod {
namespace {

/// Brackets a rare event (may allocate) for the sink.
class RareEvent {
 public:
  explicit RareEvent(LiveOdometrySink& sink) : sink_(sink) { sink_.on_rare_event_begin(); }
  ~RareEvent() { sink_.on_rare_event_end(); }
  RareEvent(const RareEvent&) = delete;
  RareEvent& operator=(const RareEvent&) = delete;

 private:
  LiveOdometrySink& sink_;
};

}  // namespace

bool plausible_imu(const ImuSample& s) {
  return s.accel_mps2.allFinite() && s.gyro_radps.allFinite() &&
         s.accel_mps2.cwiseAbs().maxCoeff() <= kMaxPlausibleAccel_mps2 &&
         s.gyro_radps.cwiseAbs().maxCoeff() <= kMaxPlausibleGyro_radps;
}

/// Odometry's early pose, with the sweep's receive time, to the LiveOdometrySink.
class LiveOdometry::EarlySink final : public EarlyPoseSink {
 public:
  EarlySink(LiveOdometrySink& sink, StampNs received_ns) : sink_(sink), received_ns_(received_ns) {}
  void on_pose(const OdometryResult& early) override { sink_.on_pose(early, received_ns_); }

 private:
  LiveOdometrySink& sink_;
  StampNs received_ns_;
};

namespace {
SyncConfig with_fallback(const LiveOdometryConfig& c) {
  SyncConfig s = c.sync;
  s.lidar_only_after_ns = c.imu_fallback ? c.imu_timeout_ns : 0;
  return s;
}
}  // namespace

LiveOdometry::LiveOdometry(const LiveOdometryConfig& config, Odometry odometry)
    : config_(config),
      odometry_(std::move(odometry)),
      sync_(with_fallback(config)),
      localization_(config.localization),
      lidar_arrival_(config.clock_jump_ns),
      imu_arrival_(config.clock_jump_ns) {}

void LiveOdometry::push_imu(const ImuSample& sample, StampNs received_ns, LiveOdometrySink& sink) {
  ++counters_.imu_samples;
  if (!plausible_imu(sample)) {  // no measurement: as if it had not come
    ++counters_.imu_implausible;
    return;
  }
  check_imu_continuity(sample, received_ns, sink);
  imu_reference_ = sample;
  have_imu_reference_ = true;
  sync_.push_imu(sample);
  process_ready(sink);
}

void LiveOdometry::push_scan(LidarScan& scan, StampNs received_ns, LiveOdometrySink& sink) {
  ++counters_.scans;
  check_scan_continuity(scan, received_ns, sink);
  last_scan_end_ns_ = scan.end_ns;
  arrivals_[arrival_next_++ % kArrivalSlots] = {scan.end_ns, received_ns};
  // The filled points go to the synchronizer; the caller's scan gets a buffer the synchronizer no
  // longer needs (capacity kept).
  LidarScan filled;
  filled.points.swap(scan.points);
  filled.start_ns = scan.start_ns;
  filled.end_ns = scan.end_ns;
  sync_.push_scan(std::move(filled));
  (void)sync_.recycle(scan.points);
  process_ready(sink);
}

void LiveOdometry::process_ready(LiveOdometrySink& sink) {
  while (sync_.pop(bundle_)) process(bundle_, sink);
  update_sync_counters();
}

void LiveOdometry::update_sync_counters() {
  counters_.sync = sync_.counters();
  counters_.imu_lag_ns = sync_.imu_lag_ns();
}

void LiveOdometry::reinitialise(const char* what, StampNs amount_ns, LiveOdometrySink& sink,
                                const char* limit_key, StampNs limit_ns) {
  const RareEvent rare_event(sink);
  const int n =
      limit_key != nullptr
          ? std::snprintf(reason_.data(), reason_.size(), "%s%.2f s (%s %.2f s)", what,
                          to_seconds(amount_ns), limit_key, to_seconds(limit_ns))
          : std::snprintf(reason_.data(), reason_.size(), "%s%.2f s", what, to_seconds(amount_ns));
  reason_length_ = std::min(static_cast<std::size_t>(std::max(n, 0)), reason_.size() - 1);
  odometry_.reset();
  sync_.reset();
  sync_.set_time_offset(config_.sync.time_offset_s);  // the estimate starts again too
  // Continuity is judged afresh from the next sweep and sample (one event, one reset: a sensor
  // clock jump seen first in the sweeps is not counted again in the IMU samples).
  last_scan_end_ns_ = 0;
  have_imu_reference_ = false;
  lidar_arrival_.reset();
  imu_arrival_.reset();
  bridge_end_ns_ = kNoBridge;
  last_processed_end_ns_ = 0;
  lost_since_ns_ = 0;
  localization_.on_reset();  // the next run starts at the last pose: relocalise there
  counters_.localization_state = localization_.state();
  counters_.imu_mode = ImuMode::kTight;
  ++counters_.resets;
  update_sync_counters();
  sink.on_reset(last_reset_reason());
}

/// An IMU sample after a gap longer than imu_gap_ns (or after its clock jumped): the state cannot
/// be propagated across that, the estimator starts again with this sample.
void LiveOdometry::check_imu_continuity(const ImuSample& sample, StampNs received_ns,
                                        LiveOdometrySink& sink) {
  if (!have_imu_reference_) {
    (void)imu_arrival_.observe(sample.stamp_ns, received_ns);  // sets the floor
    return;
  }
  const StampNs step = sample.stamp_ns - imu_reference_.stamp_ns;
  if (step < -config_.clock_jump_ns) {
    ++counters_.clock_jumps;
    reinitialise("IMU clock jumped back by ", -step, sink);
    return;
  }
  // The sensor's clock jumped ahead when a sample arrives earlier than any delay allows
  // (arrival_offset.hpp); otherwise a long step is a gap: the samples stopped for that long.
  if (const StampNs jump = imu_arrival_.observe(sample.stamp_ns, received_ns); jump > 0) {
    ++counters_.clock_jumps;
    reinitialise("IMU clock jumped ahead by ", jump, sink);
    return;
  }
  const bool fallback = config_.imu_fallback && odometry_.initialized();
  if (fallback && step > config_.imu_timeout_ns) {
    // The IMU is back after an outage the sweeps went through on LiDAR-only: its stream starts
    // afresh (no bundle interpolates across the outage), tight coupling resumes with the first
    // sweep it covers.
    ++counters_.imu_restarts;
    if (step > config_.imu_gap_ns) {
      ++counters_.imu_gaps;
      counters_.last_imu_gap_ns = step;
    }
    sync_.restart_imu();
    return;
  }
  if (step <= config_.imu_gap_ns) return;
  ++counters_.imu_gaps;
  counters_.last_imu_gap_ns = step;
  reinitialise("IMU gap of ", step, sink);
}

/// A sweep after a clock jump re-initialises; after a LiDAR gap (the IMU went on) the state is
/// carried across the gap by an empty bridging sweep over it, which the synchronizer pairs with
/// the IMU samples of the gap and Odometry only propagates through (a skipped scan propagates the
/// pose, odometry.hpp), instead of holding the next sweep's first sample across the whole gap.
/// Gaps longer than lidar_gap_ns re-initialise: IMU-only propagation drifts.
void LiveOdometry::check_scan_continuity(const LidarScan& scan, StampNs received_ns,
                                         LiveOdometrySink& sink) {
  if (last_scan_end_ns_ == 0) {
    (void)lidar_arrival_.observe(scan.end_ns, received_ns);  // the first: sets the floor
    return;
  }
  if (scan.end_ns + config_.clock_jump_ns < last_scan_end_ns_) {
    ++counters_.clock_jumps;
    reinitialise("LiDAR clock jumped back by ", last_scan_end_ns_ - scan.end_ns, sink);
    return;
  }
  // A sweep that arrives earlier than any delay allows: the sensor's clock jumped ahead. A
  // receive gap (the process stopped, kernel drops) only delays arrivals: a LiDAR gap below.
  if (const StampNs jump = lidar_arrival_.observe(scan.end_ns, received_ns); jump > 0) {
    ++counters_.clock_jumps;
    reinitialise("LiDAR clock jumped ahead by ", jump, sink);
    return;
  }
  const StampNs gap = scan.start_ns - last_scan_end_ns_;
  if (gap <= config_.lidar_gap_min_ns) return;
  ++counters_.lidar_gaps;
  counters_.last_lidar_gap_ns = gap;
  if (gap > config_.lidar_gap_ns) {
    reinitialise("LiDAR gap of ", gap, sink, "runtime.lidar_gap", config_.lidar_gap_ns);
    return;
  }
  const RareEvent rare_event(sink);  // may grow the synchronizer's queue once
  LidarScan bridge;
  (void)sync_.recycle(bridge.points);  // a spare with capacity: the spares keep theirs
  bridge.start_ns = last_scan_end_ns_;
  bridge.end_ns = scan.start_ns;
  bridge_end_ns_ = bridge.end_ns;
  sync_.push_scan(std::move(bridge));
}

/// The time per mode and the switches between IMU use and LiDAR-only (initialising scans do not
/// count: there is no mode before the state).
void LiveOdometry::count_imu_mode(const OdometryResult& r) {
  if (!r.has_pose) return;
  const ImuMode mode = r.health.imu_mode;
  const auto m = static_cast<std::size_t>(mode) % kImuModes;
  if (last_processed_end_ns_ != 0 && r.stamp_ns > last_processed_end_ns_) {
    counters_.imu_mode_ns[m] += r.stamp_ns - last_processed_end_ns_;
  }
  last_processed_end_ns_ = r.stamp_ns;
  ++counters_.imu_mode_scans[m];
  const bool was_lidar_only = counters_.imu_mode == ImuMode::kLidarOnly;
  if (mode == ImuMode::kLidarOnly && !was_lidar_only) ++counters_.imu_fallbacks;
  if (mode != ImuMode::kLidarOnly && was_lidar_only) ++counters_.imu_returns;
  counters_.imu_mode = mode;
}

void LiveOdometry::process(const ScanBundle& bundle, LiveOdometrySink& sink) {
  if (bundle.scan.end_ns == bridge_end_ns_ && bundle.scan.points.empty()) {
    (void)odometry_.process(bundle);  // propagates the state across the gap; no pose
    bridge_end_ns_ = kNoBridge;
    ++counters_.lidar_gaps_bridged;
    return;
  }
  StampNs received_ns = 0;
  for (const auto& [end_ns, received] : arrivals_) {
    if (end_ns == bundle.scan.end_ns) received_ns = received;
  }
  // The pose goes out as soon as the update is done (EarlyPoseSink), before the map insert.
  EarlySink early(sink, received_ns);
  localization_.before_scan(odometry_);
  OdometryResult r = odometry_.process(bundle, &early);
  if (localization_.state() == LocalizationState::kRelocalizing && r.has_pose) {
    // A relocalisation attempt: the map's points copied, search structures built (a rare
    // event: it allocates). On success the state is on the map from here on.
    const RareEvent rare_event(sink);
    if (localization_.after_scan(odometry_, r)) r.state = odometry_.state();
  } else {
    (void)localization_.after_scan(odometry_, r);
  }
  counters_.localization_state = localization_.state();
  counters_.localization = localization_.counters();
  // The next sweeps are paired with IMU data up to their end under the current offset estimate
  // (the configured one while it is not estimated): propagating past the last sample would
  // hold it, an error that grows with the offset and pulls the estimate further.
  if (odometry_.initialized()) sync_.set_time_offset(odometry_.state().time_offset_s);
  ++counters_.scans_processed;
  const auto status = static_cast<std::size_t>(r.health.status);
  ++counters_.status_counts[status % counters_.status_counts.size()];
  counters_.last_status = r.health.status;
  count_imu_mode(r);
  if (r.health.status == OdometryStatus::kSkipped)
    counters_.last_skip_reason = r.health.skip_reason;
  sink.on_scan(r);
  // On a prior map the localisation decides what lost means (it relocalises instead).
  if (localization_.state() == LocalizationState::kOff) check_lost(bundle, r, sink);
}

void LiveOdometry::request_pose(const RelocalizationGuess& guess) {
  localization_.request(guess);
  counters_.localization_state = localization_.state();
  counters_.localization = localization_.counters();
  if (localization_.state() == LocalizationState::kOff) {
    odometry_.set_initial_pose(guess.position, guess.yaw_rad);
  }
}

/// Scans that keep failing to match the map (the estimate left it: diverged, or the map is of
/// another place) are skipped one by one; past lost_timeout_ns of them the estimator starts
/// again, a new odometry frame, rather than skipping for ever.
void LiveOdometry::check_lost(const ScanBundle& bundle, const OdometryResult& r,
                              LiveOdometrySink& sink) {
  if (!r.health.no_map_match) {
    if (r.health.status != OdometryStatus::kSkipped) lost_since_ns_ = 0;
    return;
  }
  if (lost_since_ns_ == 0) lost_since_ns_ = bundle.scan.start_ns;
  const StampNs lost_ns = bundle.scan.end_ns - lost_since_ns_;
  if (config_.lost_timeout_ns <= 0 || lost_ns <= config_.lost_timeout_ns) return;
  ++counters_.lost;
  lost_since_ns_ = 0;
  reinitialise("lost: no scan matched the map for ", lost_ns, sink, "runtime.lost_timeout",
               config_.lost_timeout_ns);
}

}  // namespace liod
