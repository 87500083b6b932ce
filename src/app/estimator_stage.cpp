#include "estimator_stage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <span>
#include <thread>
#include <utility>
#include <vector>

#include "host_clock.hpp"
#include "liod/dataset/map_file.hpp"
#include "liod/runtime/thread_role.hpp"
#include "liod/setup/version.hpp"

namespace liod::app {

EstimatorStage::EstimatorStage(LiveOdometry live, const EstimatorLinks& links,
                               std::optional<setup::PriorMapKeeper> prior)
    : live_(std::move(live)), links_(links), prior_(std::move(prior)) {
  sink_.self = this;
}

EstimatorStage::~EstimatorStage() {
  if (saver_.joinable()) saver_.join();
}

namespace {

/// The points as liod's map file (atomically), stamped with this version: the points written.
std::expected<std::size_t, std::string> write_map_file(const std::filesystem::path& path,
                                                       const std::vector<Eigen::Vector3f>& points) {
  dataset::MapFileInfo info;
  info.liod_version = setup::version();
  if (auto ok = dataset::write_map(path, points, info); !ok) return std::unexpected(ok.error());
  return points.size();
}

}  // namespace

/// The whole run's map, with a prior map's tiles not loaded now (mapping_on_prior keeps them);
/// an unreadable prior file is an error (a save without those tiles would lose them).
std::expected<std::vector<Eigen::Vector3f>, std::string> EstimatorStage::map_copy() const {
  std::vector<Eigen::Vector3f> points;
  live_.odometry().full_map_points(points);
  if (prior_.has_value()) {
    if (auto ok = prior_->append_unloaded(points); !ok) return std::unexpected(ok.error());
  }
  return points;
}

bool EstimatorStage::request_save(const std::filesystem::path& path) {
  const std::lock_guard lock(save_mutex_);
  if (saving_.load(std::memory_order_acquire) || save_requested_.load()) return false;
  save_path_ = path;
  save_requested_.store(true, std::memory_order_release);
  links_.wake.notify();
  return true;
}

std::optional<MapSaveOutcome> EstimatorStage::take_save_outcome() {
  const std::lock_guard lock(save_mutex_);
  std::optional<MapSaveOutcome> out = std::move(save_outcome_);
  save_outcome_.reset();
  return out;
}

/// A requested save: the copy here, between inputs (the estimator's own map: no lock), the
/// write on the saver thread (a large map's file takes longer than a scan period).
void EstimatorStage::start_requested_save() {
  if (!save_requested_.load(std::memory_order_acquire)) return;
  const runtime::HousekeepingScope rare_event;  // an operator's or a timer's request: rare
  std::filesystem::path path;
  {
    const std::lock_guard lock(save_mutex_);
    path = save_path_;
    saving_.store(true, std::memory_order_release);
    save_requested_.store(false, std::memory_order_release);
  }
  if (saver_.joinable()) saver_.join();  // the previous one has finished (saving_ was false)
  const auto t0 = std::chrono::steady_clock::now();
  auto points = map_copy();
  const double copy_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!points) {
    const std::lock_guard lock(save_mutex_);
    save_outcome_ = MapSaveOutcome{path.string(), std::unexpected(points.error()), copy_ms, 0.0};
    saving_.store(false, std::memory_order_release);
    return;
  }
  saver_ = std::thread([this, path, copy_ms, points = std::move(*points)] {
    const auto t1 = std::chrono::steady_clock::now();
    MapSaveOutcome o{path.string(), write_map_file(path, points), copy_ms, 0.0};
    o.write_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    const std::lock_guard lock(save_mutex_);
    save_outcome_ = std::move(o);
    saving_.store(false, std::memory_order_release);
  });
}

std::expected<std::size_t, std::string> EstimatorStage::save_map(
    const std::filesystem::path& path) const {
  auto points = map_copy();
  if (!points) return std::unexpected(points.error());
  return write_map_file(path, *points);
}

void EstimatorStage::take_pose_requests(std::shared_ptr<publish::PoseRequestSlot> slot,
                                        const publish::RigidTransform& T_base_imu,
                                        std::string map_frame) {
  requests_ = std::move(slot);
  T_base_imu_ = T_base_imu;
  map_frame_ = std::move(map_frame);
}

/// A pending pose request into the localisation: the base's pose in the map turned into the
/// IMU's, its covariance into the search region (3 sigma).
void EstimatorStage::take_pose_request() {
  if (!requests_ || !requests_->take(request_)) return;
  const runtime::HousekeepingScope rare_event;  // an operator's request: rare
  if (!request_.frame_id.empty() && request_.frame_id != map_frame_) {
    ++localization_.requests_refused;
    localization_.last_refusal = "header.frame_id is not publish.map_frame";
    report_localization();
    return;
  }
  const publish::RigidTransform T_map_base{request_.orientation.normalized().toRotationMatrix(),
                                           request_.position_m};
  const publish::RigidTransform T_map_imu = T_map_base * T_base_imu_;
  if (!T_map_imu.t_m.allFinite() || !T_map_imu.R.allFinite()) {
    ++localization_.requests_refused;
    localization_.last_refusal = "pose not finite";
    report_localization();
    return;
  }
  constexpr double kPi = 3.14159265358979323846;
  const double var_xy = std::max(request_.covariance(0, 0), request_.covariance(1, 1));
  const double var_yaw = request_.covariance(5, 5);
  RelocalizationGuess g;
  g.position = T_map_imu.t_m;
  g.radius_m = std::clamp(3.0 * std::sqrt(std::max(var_xy, 0.0)), 1.0, 30.0);
  g.yaw_rad = std::atan2(T_map_imu.R(1, 0), T_map_imu.R(0, 0));
  g.yaw_radius_rad = std::clamp(3.0 * std::sqrt(std::max(var_yaw, 0.0)), 10.0 * kPi / 180.0, kPi);
  if (!std::isfinite(g.radius_m)) g.radius_m = 30.0;
  if (!std::isfinite(g.yaw_radius_rad)) g.yaw_radius_rad = kPi;
  // The prior map's tiles around the guess first (it may be far from the current pose).
  if (prior_.has_value() && !prior_->update(live_.odometry(), g.position)) prior_.reset();
  live_.request_pose(g);
  ++localization_.requests_taken;
  report_localization();
}

/// The localisation's state for /diagnostics (a lock; only on a prior map).
void EstimatorStage::report_localization() {
  const LiveCounters& c = live_.counters();
  localization_.state = c.localization_state;
  localization_.counters = c.localization;
  links_.counters.set_localization(localization_);
}

void EstimatorStage::run(const std::atomic<bool>& stop) {
  for (bool last_pass = false; !last_pass;) {
    last_pass = stop.load(std::memory_order_acquire);
    if (!last_pass) {
      (void)links_.wake.wait_for([this] { return next_input() != NextInput::kWait; },
                                 std::chrono::milliseconds(100));
    }
    take_pose_request();
    start_requested_save();
    for (NextInput n = next_input(); n != NextInput::kWait; n = next_input()) take(n);
    mirror_counters();
    // Alive: every pass ends with nothing it may take yet (a head waits at most
    // kArrivalWaitBudgetNs), so a recent pass is the watchdog's "not hung".
    links_.counters.pass_ns.store(steady_ns(), std::memory_order_release);
  }
}

/// The two rings' heads in receive-time order (arrival_order.hpp), so that LiveOdometry sees the
/// sequence a replay of the same datagrams gives. A head waits while the other stream may still
/// deliver something received earlier; the waiting stream's thread wakes the estimator when its
/// watermark passes the head. A head older than kArrivalWaitBudgetNs goes anyway, counted.
NextInput EstimatorStage::next_input() {
  for (int look = 0;; ++look) {
    // The watermarks first: what they cover is in the rings by then (released before them).
    ArrivalHeads h;
    h.imu_watermark = links_.imu_watermark.delivered.load(std::memory_order_seq_cst);
    h.scan_watermark = links_.scan_watermark.delivered.load(std::memory_order_seq_cst);
    if (!have_imu_head_) have_imu_head_ = links_.imu.try_pop(imu_head_);
    if (!have_scan_head_) have_scan_head_ = links_.scans.receive(scan_head_);
    if (have_imu_head_) h.imu = imu_head_.received_ns;
    if (have_scan_head_) h.scan = scan_head_.received_ns;
    const NextInput n = next_in_arrival_order(h);
    const bool waits = n == NextInput::kWait && (h.imu || h.scan);
    // What the estimator waits for: the thread whose watermark passes it notifies.
    links_.imu_watermark.needed.store(waits && h.scan ? *h.scan : kNoWatermarkLimit,
                                      std::memory_order_seq_cst);
    links_.scan_watermark.needed.store(waits && h.imu ? *h.imu : kNoWatermarkLimit,
                                       std::memory_order_seq_cst);
    if (!waits) return n;
    // A second look after the needs are stored: a watermark advanced before its thread could
    // see the need is seen here.
    if (look == 0) continue;
    const StampNs oldest = h.imu ? *h.imu : *h.scan;
    if (realtime_ns() - oldest <= kArrivalWaitBudgetNs) return NextInput::kWait;
    links_.counters.out_of_arrival_order.fetch_add(1, std::memory_order_relaxed);
    return h.imu ? NextInput::kImu : NextInput::kScan;
  }
}

void EstimatorStage::take(NextInput which) {
  if (which == NextInput::kImu) {
    have_imu_head_ = false;
    taking_received_ns_ = imu_head_.received_ns;
    last_imu_ = imu_head_;
    have_imu_ = true;
    live_.push_imu(imu_head_.sample, imu_head_.received_ns, sink_);
    return;
  }
  // The filled points go to the estimator; the channel object goes back to the LiDAR thread
  // with a buffer the synchronizer no longer needs (capacity kept), so the LiDAR thread fills
  // the next sweep without allocating.
  have_scan_head_ = false;
  taking_received_ns_ = scan_head_.received_ns;
  taken_[taken_next_++ % kTakenSlots] = {scan_head_.received_ns, scan_head_.queued_ns,
                                         realtime_ns()};
  live_.push_scan(scan_head_.scan, scan_head_.received_ns, sink_);
  links_.scans.release(std::move(scan_head_));
  scan_head_ = ScanSlot{};
}

/// LiveOdometry's counters for the other threads.
void EstimatorStage::mirror_counters() {
  const LiveCounters& c = live_.counters();
  EstimatorCounters& e = links_.counters;
  constexpr auto kRelaxed = std::memory_order_relaxed;
  e.scans_processed.store(c.scans_processed, kRelaxed);
  for (std::size_t i = 0; i < e.status_counts.size(); ++i) {
    e.status_counts[i].store(c.status_counts[i], kRelaxed);
  }
  e.last_skip_reason.store(c.last_skip_reason);
  e.status.store(static_cast<int>(c.last_status), kRelaxed);
  e.imu_gaps.store(c.imu_gaps, kRelaxed);
  e.last_imu_gap_ns.store(c.last_imu_gap_ns, kRelaxed);
  e.lidar_gaps.store(c.lidar_gaps, kRelaxed);
  e.last_lidar_gap_ns.store(c.last_lidar_gap_ns, kRelaxed);
  e.lidar_gaps_bridged.store(c.lidar_gaps_bridged, kRelaxed);
  e.clock_jumps.store(c.clock_jumps, kRelaxed);
  e.sync_imu_late.store(c.sync.scans_given_up_imu_late, kRelaxed);
  e.sync_no_imu.store(c.sync.scans_without_imu, kRelaxed);
  e.sync_out_of_order.store(c.sync.scans_out_of_order, kRelaxed);
  e.sync_queue.store(c.sync.scans_dropped_waiting, kRelaxed);
  e.imu_lag_ns.store(c.imu_lag_ns, kRelaxed);
  e.imu_mode.store(static_cast<int>(c.imu_mode), kRelaxed);
  for (std::size_t i = 0; i < e.imu_mode_ns.size(); ++i) {
    e.imu_mode_ns[i].store(c.imu_mode_ns[i], kRelaxed);
  }
  e.imu_fallbacks.store(c.imu_fallbacks, kRelaxed);
  e.lost.store(c.lost, kRelaxed);
  e.imu_returns.store(c.imu_returns, kRelaxed);
  e.sync_lidar_only.store(c.sync.scans_lidar_only, kRelaxed);
  // Last: the publisher reads it (acquire) before the reason.
  e.resets.store(c.resets, std::memory_order_release);
}

void EstimatorStage::Sink::on_scan(const OdometryResult& result) {
  if (self->prior_.has_value() && result.has_pose) {
    // The prior map's tiles follow the pose (file reads and map inserts: housekeeping for the
    // allocation check; a tile read from the page cache costs well under a millisecond). A file
    // that became unreadable ends the upkeep: the tiles loaded stay.
    runtime::begin_housekeeping();
    if (!self->prior_->update(self->live_.odometry(), result.state.p_world_imu)) {
      self->prior_.reset();
    }
    runtime::end_housekeeping();
  }
  if (self->live_.counters().localization_state != LocalizationState::kOff) {
    self->report_localization();
  }
  EstimatorCounters& e = self->links_.counters;
  e.map_points_carved.fetch_add(result.health.map_points_carved, std::memory_order_relaxed);
  e.points_not_inserted.fetch_add(result.health.points_not_inserted, std::memory_order_relaxed);
  if (result.health.zero_velocity) e.scans_zero_velocity.fetch_add(1, std::memory_order_relaxed);
  self->mirror_counters();
  self->links_.counters.last_progress_ns.store(steady_ns(), std::memory_order_relaxed);
  self->links_.counters.initialized.store(self->live_.odometry().initialized(),
                                          std::memory_order_relaxed);
}
void EstimatorStage::Sink::on_rare_event_begin() {
  runtime::begin_housekeeping();
}
void EstimatorStage::Sink::on_rare_event_end() {
  runtime::end_housekeeping();
}

/// LiveOdometry re-initialised the estimator: the reason for /diagnostics and the log, and the
/// high-rate poses stop until the next scan update. A rare event: it may allocate.
void EstimatorStage::on_reset(std::string_view reason) {
  const runtime::HousekeepingScope rare_event;  // the reason's string
  links_.counters.set_reset_reason(reason);
  links_.counters.initialized.store(false, std::memory_order_relaxed);
  mirror_counters();
  Output o;
  o.kind = Output::Kind::kReset;
  push_output(std::move(o));
}

/// A scan's pose, from Odometry::process before its map insert, to the publisher.
void EstimatorStage::push_pose(const OdometryResult& r, StampNs received_ns) {
  Output o;
  o.kind = Output::Kind::kScan;
  o.sensor_ns = r.stamp_ns;
  o.mapped = have_imu_ && last_imu_.mapped;
  o.host_minus_sensor_ns = last_imu_.host_minus_sensor_ns;
  o.state = r.state;
  o.start = {live_.odometry().initial_state().R_world_imu,
             live_.odometry().initial_state().p_world_imu};
  o.covariance = r.covariance;
  // The raw reading: make_odometry_message subtracts the state's gyro bias.
  o.gyro_radps = have_imu_ ? last_imu_.sample.gyro_radps : r.state.bg;
  o.status = r.health.status;
  o.min_info_pos = r.health.min_info_pos;
  o.min_info_rot = r.health.min_info_rot;
  o.weak_pos_dir = r.health.weak_pos_dir;
  o.remapped_pos_dims = r.health.remapped_pos_dims;
  o.zero_velocity = r.health.zero_velocity;
  o.map_points = r.health.map_points;
  o.valid_correspondences = r.health.valid_correspondences;
  o.total_ms = r.timing.total_ms;
  o.received_ns = received_ns;
  // The breakdown's stamps; r.timing.total_ms is the update's time up to this pose.
  o.stages.posed_ns = realtime_ns();
  o.stages.started_ns = o.stages.posed_ns - static_cast<StampNs>(r.timing.total_ms * 1e6);
  o.stages.covered_ns = taking_received_ns_;
  for (const Taken& t : taken_) {
    if (t.received_ns == received_ns && received_ns != 0) {
      o.stages.queued_ns = t.queued_ns;
      o.stages.taken_ns = t.taken_ns;
    }
  }
  // The pose first: the registered scan's copy does not delay it.
  if (links_.clouds == nullptr) {
    push_output(std::move(o));
    return;
  }
  CloudSlot header;  // the cloud's stamps and pose (no points: no allocation)
  header.sensor_ns = o.sensor_ns;
  header.mapped = o.mapped;
  header.host_minus_sensor_ns = o.host_minus_sensor_ns;
  header.start = o.start;
  header.R_world_imu = o.state.R_world_imu;
  header.p_world_imu = o.state.p_world_imu;
  push_output(std::move(o));
  push_cloud(header);
}

/// The registered scan to the publisher: copied into a recycled, reserved buffer (no
/// allocation); dropped and counted when the publisher still holds both buffers.
void EstimatorStage::push_cloud(const CloudSlot& header) {
  CloudSlot c;
  if (!links_.clouds->acquire(c)) {
    links_.counters.clouds_dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::span<const Eigen::Vector3f> pts = live_.odometry().last_registered_scan();
  const std::size_t n = std::min(pts.size(), kMaxCloudPoints);
  if (n < pts.size()) links_.counters.clouds_truncated.fetch_add(1, std::memory_order_relaxed);
  std::vector<Eigen::Vector3f> buffer = std::move(c.points_odom_m);  // reserved: kept
  c = header;  // its stamps and pose (an empty vector: no allocation)
  c.points_odom_m = std::move(buffer);
  c.points_odom_m.assign(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(n));
  links_.clouds->publish(std::move(c));
  links_.outputs_notifier.notify();
}

void EstimatorStage::push_output(Output&& o) {
  if (links_.outputs.push_drop_oldest(std::move(o))) {
    links_.counters.outputs_dropped.fetch_add(1, std::memory_order_relaxed);
  }
  links_.outputs_notifier.notify();
}

}  // namespace liod::app
