#include "diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "liod/math/so3.hpp"

namespace liod::app {
namespace {

using Level = publish::DiagnosticEntry::Level;
using Values = std::vector<std::pair<std::string, std::string>>;

std::string n(std::uint64_t v) {
  return std::to_string(v);
}
const char* flag(bool b) {
  return b ? "true" : "false";
}

std::string inputs_message(const PipelineSnapshot& s, const DiagnosticsContext& c) {
  if (c.giving_up && !c.lidar_stale && !c.imu_stale) {
    return "scans given up waiting for IMU data (IMU " + seconds_text(s.imu_lag_ns) +
           " s behind the LiDAR, runtime.imu_wait " + seconds_text(from_seconds(c.imu_wait_s)) +
           " s)";
  }
  if (c.lidar_stale && c.imu_stale) {
    return c.ready ? "LiDAR and IMU inputs stalled" : "waiting for data";
  }
  if (c.lidar_stale) return "LiDAR input stalled";
  if (c.imu_stale) return "IMU input stalled";
  return c.ready ? "ok" : "waiting for data";
}

publish::DiagnosticEntry inputs(const PipelineSnapshot& s, const DiagnosticsContext& c) {
  publish::DiagnosticEntry in;
  in.name = "liod: inputs";
  in.hardware_id = c.lidar_model;
  in.level = (c.lidar_stale || c.imu_stale || c.giving_up) ? Level::kError : Level::kOk;
  in.message = inputs_message(s, c);
  in.values = {{"lidar_datagrams", n(s.lidar_datagrams)},
               {"imu_datagrams", n(s.imu_datagrams)},
               {"lidar_kernel_drops", n(s.lidar_kernel_drops)},
               {"lidar_filtered_source", n(s.lidar_filtered_source)},
               {"lidar_receive_errors", n(s.lidar_receive_errors)},
               {"lidar_receive_error", c.lidar_receive_error},
               {"scans_received", n(s.scans_received)},
               {"scans_dropped", n(s.scans_dropped)},
               {"scans_given_up_imu_late", n(s.scans_given_up_imu_late)},
               {"scans_given_up_no_imu", n(s.scans_given_up_no_imu)},
               {"scans_given_up_out_of_order", n(s.scans_given_up_out_of_order)},
               {"scans_given_up_queue", n(s.scans_given_up_queue)},
               {"imu_lag_s", seconds_text(s.imu_lag_ns)},
               {"imu_samples", n(s.imu_samples)},
               {"imu_dropped", n(s.imu_dropped)},
               {"stamps_unmapped", n(s.stamps_unmapped)},
               {"imu_source", c.imu_source},
               {"imu_clock_placed", n(s.clock_placed)},
               {"imu_clock_unplaced", n(s.clock_unplaced)},
               {"lidar_stalled", flag(c.lidar_stale)},
               {"imu_stalled", flag(c.imu_stale)},
               {"lidar_malformed", n(s.lidar_malformed)},
               {"lidar_dropped", n(s.lidar_late)},
               {"lidar_gaps", n(s.lidar_gaps)},
               {"last_lidar_gap_s", seconds_text(s.last_lidar_gap_ns)},
               {"imu_gaps", n(s.imu_gaps)},
               {"last_imu_gap_s", seconds_text(s.last_imu_gap_ns)},
               {"clock_jumps", n(s.clock_jumps)},
               {"imu_implausible", n(s.imu_implausible)},
               {"inputs_out_of_arrival_order", n(s.out_of_arrival_order)},
               {"odometry_subscribers", n(c.odometry_subscribers)}};
  for (std::size_t i = 0; i < s.lidar_drops.count.size(); ++i) {
    in.values.emplace_back(
        "lidar_drop_" + std::string(to_string(static_cast<drivers::sensor::DropReason>(i))),
        n(s.lidar_drops.count[i]));
  }
  for (const auto& kv : c.imu_source_values) in.values.push_back(kv);
  return in;
}

/// The online calibration's current estimates (their convergence): the time offset (LiDAR minus
/// IMU clock) and the extrinsic T_imu_lidar with their 1-sigma, when estimated.
void calibration_values(const Output& o, const DiagnosticsContext& c, Values& out) {
  auto sd = [&](int i) { return std::sqrt(std::max(0.0, o.covariance(i, i))); };
  if (c.time_offset_est_en) {
    out.emplace_back("time_offset_s", std::to_string(o.state.time_offset_s));
    out.emplace_back("time_offset_std_s", std::to_string(sd(ErrIdx::kTimeOffset)));
  }
  if (c.extrinsic_est_en) {
    const Eigen::Vector3d& t = o.state.t_imu_lidar;
    const Eigen::Vector3d r = math::log_so3(o.state.R_imu_lidar) * (180.0 / std::numbers::pi);
    auto vec = [](const Eigen::Vector3d& v) {
      return std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z());
    };
    auto block_std = [&](int i) {
      return std::sqrt(std::max(0.0, o.covariance.block<3, 3>(i, i).trace()));
    };
    const double t_std = block_std(ErrIdx::kPosExt);
    const double r_std = block_std(ErrIdx::kRotExt);
    out.emplace_back("extrinsic_T_m", vec(t));
    out.emplace_back("extrinsic_T_std_m", std::to_string(t_std));
    out.emplace_back("extrinsic_rotvec_deg", vec(r));
    out.emplace_back("extrinsic_R_std_deg", std::to_string(r_std * 180.0 / std::numbers::pi));
  }
}

publish::DiagnosticEntry estimator(const PipelineSnapshot& s, const DiagnosticsContext& c) {
  publish::DiagnosticEntry est;
  est.name = "liod: estimator";
  const auto status = static_cast<OdometryStatus>(s.status);
  const auto mode = static_cast<ImuMode>(s.imu_mode);
  est.level = status == OdometryStatus::kDegenerate || status == OdometryStatus::kSkipped ||
                      mode != ImuMode::kTight
                  ? Level::kWarn
                  : Level::kOk;
  est.message = to_string(status);
  if (mode != ImuMode::kTight) est.message += std::string(" (") + to_string(mode) + ")";
  est.values = {{"scans_processed", n(s.scans_processed)},
                {"odometry_published", n(s.odometry_published)},
                {"resets", n(s.resets)},
                {"last_reset", c.last_reset},
                {"lidar_gaps_bridged", n(s.lidar_gaps_bridged)},
                {"mode", to_string(mode)},
                {"imu_fallbacks", n(s.imu_fallbacks)},
                {"lost", n(s.lost)},
                {"imu_returns", n(s.imu_returns)},
                {"scans_lidar_only", n(s.scans_lidar_only)},
                {"degenerate_scans",
                 n(s.status_counts[static_cast<std::size_t>(OdometryStatus::kDegenerate)])},
                {"map_points_carved", n(s.map_points_carved)},
                {"points_not_inserted", n(s.points_not_inserted)},
                {"scans_zero_velocity", n(s.scans_zero_velocity)}};
  for (std::size_t i = 0; i < s.imu_mode_ns.size(); ++i) {
    est.values.emplace_back(std::string("time_") + to_string(static_cast<ImuMode>(i)) + "_s",
                            seconds_text(s.imu_mode_ns[i]));
  }
  if (c.last != nullptr) {
    est.values.emplace_back("map_points", n(c.last->map_points));
    est.values.emplace_back("min_info_pos", std::to_string(c.last->min_info_pos));
    est.values.emplace_back("min_info_rot", std::to_string(c.last->min_info_rot));
    // The least constrained position direction, in the odom frame (its sign is arbitrary), and
    // whether the update left it to the IMU.
    const Eigen::Vector3d weak = canonical_axis(c.odom_origin.R_odom_world * c.last->weak_pos_dir);
    est.values.emplace_back("weak_axis_x", std::to_string(weak.x()));
    est.values.emplace_back("weak_axis_y", std::to_string(weak.y()));
    est.values.emplace_back("weak_axis_z", std::to_string(weak.z()));
    est.values.emplace_back("degenerate", flag(static_cast<OdometryStatus>(c.last->status) ==
                                               OdometryStatus::kDegenerate));
    est.values.emplace_back("weak_axes_left_to_imu", std::to_string(c.last->remapped_pos_dims));
    est.values.emplace_back("at_rest", flag(c.last->zero_velocity));
    est.values.emplace_back("correspondences", std::to_string(c.last->valid_correspondences));
    est.values.emplace_back("scan_time_ms", std::to_string(c.last->total_ms));
    calibration_values(*c.last, c, est.values);
  }
  // Receive -> publish latency since start: the scan's last datagram to its odometry, an IMU
  // sample to its high-rate pose.
  const Values latency = {{"scan_latency_p50_ms", std::to_string(s.scan_latency.p50_ms)},
                          {"scan_latency_p99_ms", std::to_string(s.scan_latency.p99_ms)},
                          {"scan_latency_max_ms", std::to_string(s.scan_latency.max_ms)},
                          {"imu_latency_p50_ms", std::to_string(s.imu_latency.p50_ms)},
                          {"imu_latency_p99_ms", std::to_string(s.imu_latency.p99_ms)},
                          {"imu_latency_max_ms", std::to_string(s.imu_latency.max_ms)},
                          {"outputs_dropped", n(s.outputs_dropped)},
                          {"imu_rate_published", n(s.imu_rate_published)},
                          {"imu_rate_paused", n(s.imu_rate_paused)}};
  est.values.insert(est.values.end(), latency.begin(), latency.end());
  if (c.clouds) {
    est.values.emplace_back("clouds_published", n(s.clouds_published));
    est.values.emplace_back("clouds_dropped", n(s.clouds_dropped));
    est.values.emplace_back("clouds_truncated", n(s.clouds_truncated));
  }
  return est;
}

/// On a prior map: "liod: localization": tracking (OK), relocalizing (WARN: no pose on the map
/// yet, or lost), off (relocalisation disabled: the initial pose is trusted).
publish::DiagnosticEntry localization(const DiagnosticsContext& c) {
  publish::DiagnosticEntry e;
  e.name = "liod: localization";
  const EstimatorCounters::Localization& l = c.localization;
  const LocalizationCounters& lc = l.counters;
  e.level = l.state == LocalizationState::kRelocalizing ? Level::kWarn : Level::kOk;
  e.message = to_string(l.state);
  if (l.state == LocalizationState::kRelocalizing && lc.attempts > 0 && !lc.last_success) {
    e.message += std::string(": last attempt lost (") + lc.last_reason + ")";
  }
  e.values = {{"mode", c.map_mode},
              {"state", to_string(l.state)},
              {"match_fraction", std::to_string(lc.match_fraction)},
              {"relocalizations", n(lc.attempts)},
              {"relocalized", n(lc.successes)},
              {"lost", n(lc.losses)},
              {"last_inlier_fraction", std::to_string(lc.last_inlier_fraction)},
              {"last_rms_m", std::to_string(lc.last_rms_m)},
              {"last_ambiguity_ratio", std::to_string(lc.last_ambiguity_ratio)},
              {"last_failure", lc.last_reason},
              {"pose_requests_received", n(c.pose_requests_received)},
              {"pose_requests_taken", n(l.requests_taken)},
              {"pose_requests_refused", n(l.requests_refused)},
              {"last_refusal", l.last_refusal}};
  return e;
}

}  // namespace

std::string seconds_text(StampNs ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", to_seconds(ns));
  return buf;
}

std::vector<publish::DiagnosticEntry> diagnostic_entries(const PipelineSnapshot& s,
                                                         const DiagnosticsContext& c) {
  if (c.map_mode.empty()) return {inputs(s, c), estimator(s, c)};
  return {inputs(s, c), estimator(s, c), localization(c)};
}

}  // namespace liod::app
