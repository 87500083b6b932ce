/// @file replay_stats.cpp
/// liod-replay's per-scan summaries and stats JSON.

#include "liod-replay/replay_stats.hpp"

#include <sys/resource.h>

#include <algorithm>

namespace liod::tools {

using nlohmann::json;

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;
}

json percentiles(const eval::StreamingSummary& s) {
  if (s.count() == 0) return json{{"count", 0}};
  return json{{"count", s.count()},        {"mean", s.mean()},          {"p50", s.percentile(0.50)},
              {"p95", s.percentile(0.95)}, {"p99", s.percentile(0.99)}, {"max", s.max()},
              {"exact", s.exact()}};
}

ReplayStats::ReplayStats() {
  rss_by_minute_.reserve(kReservedMinutes);
}

void ReplayStats::add(const OdometryResult& r) {
  if (first_stamp_ == 0) first_stamp_ = r.stamp_ns;
  const double minutes = to_seconds(r.stamp_ns - first_stamp_) / 60.0;
  if (minutes >= static_cast<double>(rss_by_minute_.size() + 1)) {
    rss_by_minute_.emplace_back(minutes, peak_rss_mb());
  }
  ++status_count_[to_string(r.health.status)];
  if (r.health.status == OdometryStatus::kSkipped) ++skip_count_[r.health.skip_reason];
  max_map_ = std::max(max_map_, r.health.map_points);
  if (r.health.status != OdometryStatus::kTracking &&
      r.health.status != OdometryStatus::kDegenerate) {
    return;
  }
  t_total_.add(r.timing.total_ms);
  const std::array<double, kStageNames.size()> values = {
      r.timing.propagate_ms,
      r.timing.preprocess_ms,
      r.timing.deskew_ms,
      r.timing.downsample_ms,
      r.timing.update_ms,
      r.timing.map_ms,
      static_cast<double>(r.health.points_downsampled),
      r.health.min_info_pos,
      r.health.min_info_rot};
  for (std::size_t i = 0; i < values.size(); ++i) t_stage_[i].add(values[i]);
  sum_iter_ += r.health.iterations;
  sum_corr_ += r.health.valid_correspondences;
  ++n_updates_;
  carved_ += r.health.map_points_carved;
  not_inserted_ += r.health.points_not_inserted;
  if (r.health.zero_velocity) ++zero_velocity_;
  if (r.health.remapped_pos_dims > 0) ++remapped_;
  if (r.health.status == OdometryStatus::kDegenerate) {
    ++degenerate_;
    degenerate_axis_ += r.health.weak_pos_dir.cwiseAbs();
  }
}

json ReplayStats::to_json(const Run& run, const LiveOdometry& live) const {
  json stats;
  stats["input"] = run.input;
  stats["scans_in_input"] = run.scans_in_input;
  stats["input_reader"] = run.input_reader;
  stats["scans_processed"] = n_updates_;
  stats["status"] = status_count_;
  stats["skipped"] = skip_count_;
  stats["degenerate_scans"] = degenerate_;
  // The weak axis of the degenerate scans (world frame, |component| averaged: the sign of an
  // eigenvector is arbitrary) and the scans whose update left a position direction to the IMU.
  const Eigen::Vector3d axis =
      degenerate_ > 0 ? Eigen::Vector3d(degenerate_axis_ / static_cast<double>(degenerate_))
                      : Eigen::Vector3d::Zero();
  stats["degenerate"] = {{"scans", degenerate_},
                         {"weak_axis_mean_abs", {axis.x(), axis.y(), axis.z()}},
                         {"scans_left_to_imu", remapped_}};
  stats["map_points_carved"] = carved_;
  stats["points_not_inserted"] = not_inserted_;
  stats["scans_zero_velocity"] = zero_velocity_;
  stats["poses_written"] = run.poses_written;
  stats["scan_time_ms"] = percentiles(t_total_);
  json stages;
  for (std::size_t i = 0; i < kStageNames.size(); ++i) {
    stages[kStageNames[i]] = percentiles(t_stage_[i]);
  }
  stats["stages"] = stages;
  const double n = static_cast<double>(n_updates_);
  stats["mean_iterations"] = n_updates_ > 0 ? sum_iter_ / n : 0.0;
  stats["mean_correspondences"] = n_updates_ > 0 ? sum_corr_ / n : 0.0;
  stats["map_points_final"] = run.map_points_final;
  stats["map_points_max"] = max_map_;
  stats["peak_rss_mb"] = run.peak_rss_mb;
  json by_minute = json::array();
  for (const auto& [minute, rss] : rss_by_minute_) {
    by_minute.push_back({{"minute", minute}, {"peak_rss_mb", rss}});
  }
  stats["peak_rss_by_minute"] = by_minute;
  stats["wall_s"] = run.wall_s;
  const LiveCounters& lc = live.counters();
  const SyncCounters& c = lc.sync;
  stats["sync"] = {{"imu_received", c.imu_received},
                   {"imu_out_of_order", c.imu_out_of_order},
                   {"imu_gaps", c.imu_gaps},
                   {"scans_received", c.scans_received},
                   {"scans_out_of_order", c.scans_out_of_order},
                   {"scans_dropped_waiting", c.scans_dropped_waiting},
                   {"scans_without_imu", c.scans_without_imu}};
  // The daemon's /diagnostics names for the same counters.
  stats["live"] = {{"resets", lc.resets},
                   {"last_reset", std::string(live.last_reset_reason())},
                   {"lidar_gaps", lc.lidar_gaps},
                   {"last_lidar_gap_s", to_seconds(lc.last_lidar_gap_ns)},
                   {"lidar_gaps_bridged", lc.lidar_gaps_bridged},
                   {"imu_gaps", lc.imu_gaps},
                   {"last_imu_gap_s", to_seconds(lc.last_imu_gap_ns)},
                   {"clock_jumps", lc.clock_jumps},
                   {"imu_implausible", run.imu_implausible},
                   {"scans_given_up_imu_late", c.scans_given_up_imu_late},
                   {"scans_given_up_no_imu", c.scans_without_imu},
                   {"scans_given_up_out_of_order", c.scans_out_of_order},
                   {"scans_given_up_queue", c.scans_dropped_waiting},
                   {"mode", to_string(lc.imu_mode)},
                   {"imu_fallbacks", lc.imu_fallbacks},
                   {"lost", lc.lost},
                   {"imu_returns", lc.imu_returns},
                   {"scans_lidar_only", c.scans_lidar_only}};
  // On a prior map: the localisation (the daemon's /diagnostics names).
  const LocalizationCounters& lz = lc.localization;
  stats["localization"] = {
      {"state", to_string(lc.localization_state)},
      {"relocalizations", lz.attempts},
      {"relocalized", lz.successes},
      {"lost", lz.losses},
      {"pose_requests", lz.requests},
      {"last_inlier_fraction", lz.last_inlier_fraction},
      {"last_rms_m", lz.last_rms_m},
      {"last_ambiguity_ratio", lz.last_ambiguity_ratio},
      {"last_failure", lz.last_reason},
      {"match_fraction", lz.match_fraction},
      // Sensor time from the first scan with a pose to the first relocalised one (null: never).
      {"time_to_first_fix_s",
       lz.first_tracking_ns != 0
           ? nlohmann::json(to_seconds(lz.first_tracking_ns - lz.first_scan_ns))
           : nlohmann::json(nullptr)}};
  for (std::size_t i = 0; i < lc.imu_mode_ns.size(); ++i) {
    stats["live"][std::string("time_") + to_string(static_cast<ImuMode>(i)) + "_s"] =
        to_seconds(lc.imu_mode_ns[i]);
  }
  return stats;
}

}  // namespace liod::tools
