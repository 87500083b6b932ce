#include "supervisor.hpp"

#include <chrono>

#include "diagnostics.hpp"

namespace liod::app {

Supervisor::Supervisor(const SupervisorLinks& links, StampNs now_ns)
    : links_(links),
      started_ns_(now_ns),
      period_ns_(from_seconds(links.cfg.publish.diagnostics_period)),
      stall_ns_(from_seconds(links.cfg.runtime.watchdog_stall)),
      input_timeout_ns_(from_seconds(links.cfg.runtime.input_timeout)),
      next_diag_ns_(now_ns),
      next_status_ns_(now_ns),
      next_watchdog_ns_(now_ns) {}

void Supervisor::log(LogLevel level, const std::string& text) const {
  if (links_.hooks.log) links_.hooks.log(level, text);
}
void Supervisor::notify(const std::string& text) const {
  if (links_.hooks.notify) links_.hooks.notify(text);
}

void Supervisor::tick(StampNs now) {
  report_events();
  const StampNs last_lidar = links_.lidar.last_packet_ns.load(std::memory_order_relaxed);
  const StampNs last_imu =
      links_.imu_source.counters().last_packet_ns.load(std::memory_order_relaxed);
  const bool lidar_stale = now - (last_lidar != 0 ? last_lidar : started_ns_) > input_timeout_ns_;
  const bool imu_stale = now - (last_imu != 0 ? last_imu : started_ns_) > input_timeout_ns_;
  report_stalls(lidar_stale, imu_stale);
  feed_watchdog(now);
  if (now >= next_status_ns_) {
    next_status_ns_ = now + kNsPerSecond;
    publish_status();
  }
  if (now >= next_diag_ns_) {
    next_diag_ns_ = now + period_ns_;
    publish_diagnostics(lidar_stale, imu_stale);
  }
}

void Supervisor::stopping() {
  // The last pose is delivered to the reliable subscribers before the participant goes (a
  // subscriber that does not acknowledge costs at most this bound of the 1 s stop budget).
  if (!links_.output.publisher().flush(std::chrono::milliseconds(300))) {
    log(LogLevel::kWarning, "stopping: not every subscriber acknowledged the last samples");
  }
  notify("STOPPING=1");
}

/// Device errors, LiDAR receive failures, resets (once each), and READY=1 once.
void Supervisor::report_events() {
  const ImuSource& source = links_.imu_source;
  if (const std::uint64_t e = source.counters().errors.load(std::memory_order_relaxed);
      e != imu_errors_seen_) {
    imu_errors_seen_ = e;
    log(LogLevel::kWarning, "IMU " + source.describe() + ": " + source.last_error() + " (" +
                                std::to_string(e) + " device errors so far)");
  }
  report_lidar_failures();
  if (const std::uint64_t n = links_.estimator.resets.load(std::memory_order_acquire);
      n != resets_logged_) {
    resets_logged_ = n;
    log(LogLevel::kWarning, "estimator re-initialised: " + links_.estimator.reset_reason() + " (" +
                                std::to_string(n) + " so far)");
  }
  if (!ready_ && links_.lidar.scans_received.load() > 0 && links_.imu.samples.load() > 0) {
    ready_ = true;
    notify("READY=1\nSTATUS=receiving LiDAR and IMU data; initialising");
    log(LogLevel::kNotice, "devices deliver data: ready");
  }
}

/// The first error of each LiDAR receive failure episode and its end.
void Supervisor::report_lidar_failures() {
  const runtime::FailureEpisodes& f = links_.lidar_failures;
  const std::string port = std::to_string(links_.lidar_stream.ports().lidar);
  if (const std::uint64_t e = f.episodes(); e != lidar_episodes_logged_) {
    lidar_episodes_logged_ = e;
    lidar_failure_open_ = true;
    log(LogLevel::kError, "LiDAR UDP " + port + ": " + f.last_error() +
                              " (retrying, waits 10 ms doubling to 1 s; " +
                              std::to_string(f.failures()) + " receive errors so far)");
  }
  if (lidar_failure_open_ && !f.failing()) {
    lidar_failure_open_ = false;
    log(LogLevel::kNotice, "LiDAR UDP " + port + ": receiving again (" +
                               std::to_string(f.failures()) + " receive errors so far)");
  }
}

void Supervisor::report_stalls(bool lidar_stale, bool imu_stale) {
  const std::string timeout = std::to_string(links_.cfg.runtime.input_timeout);
  if (lidar_stale != warned_lidar_) {
    warned_lidar_ = lidar_stale;
    log(lidar_stale ? LogLevel::kWarning : LogLevel::kNotice,
        lidar_stale
            ? "no LiDAR packets on UDP " + std::to_string(links_.lidar_stream.ports().lidar) +
                  " for " + timeout + " s"
            : "LiDAR packets arrive again");
  }
  if (imu_stale != warned_imu_) {
    warned_imu_ = imu_stale;
    log(imu_stale ? LogLevel::kWarning : LogLevel::kNotice,
        imu_stale ? "no IMU data from " + links_.imu_source.describe() + " for " + timeout + " s"
                  : "IMU data arrives again");
  }
}

/// The watchdog is fed while the estimator makes progress, or loops waiting for data with
/// nothing queued (no data yet, or an input outage, which /diagnostics and the log report: a
/// restart would not bring the sensor back and would lose the state). It is withheld when the
/// estimator stops looping or data waits without scans being processed (a hang).
void Supervisor::feed_watchdog(StampNs now) {
  const EstimatorCounters& e = links_.estimator;
  const StampNs progress = e.last_progress_ns.load(std::memory_order_relaxed);
  const bool progressing = progress != 0 && now - progress < stall_ns_;
  const bool waiting = now - e.pass_ns.load(std::memory_order_acquire) < stall_ns_;
  if (links_.hooks.watchdog_interval_ns > 0 && now >= next_watchdog_ns_ &&
      (progressing || waiting || (!ready_ && now - started_ns_ < stall_ns_))) {
    next_watchdog_ns_ = now + links_.hooks.watchdog_interval_ns;
    notify("WATCHDOG=1");
  }
}

void Supervisor::publish_status() {
  const PipelineSnapshot s = links_.snapshot();
  const char* state = !ready_ ? "waiting for data" : !s.initialized ? "initialising" : "tracking";
  notify("STATUS=" + std::string(state) + "; scans " + std::to_string(s.scans_processed) +
         ", published " + std::to_string(s.odometry_published) + ", dropped scans " +
         std::to_string(s.scans_dropped) + ", imu " + std::to_string(s.imu_samples) +
         " (placed on the host clock " + std::to_string(s.clock_placed) + ", not " +
         std::to_string(s.clock_unplaced) + ")");
}

/// /diagnostics from a snapshot (diagnostics.hpp); logs when sweeps start being given up.
void Supervisor::publish_diagnostics(bool lidar_stale, bool imu_stale) {
  const PipelineSnapshot s = links_.snapshot();
  const config::LiodConfig& cfg = links_.cfg;
  // Sweeps given up since the last diagnostics: the IMU is too late (or gone) for them.
  const std::uint64_t given_up = s.scans_given_up_imu_late + s.scans_given_up_no_imu +
                                 s.scans_given_up_out_of_order + s.scans_given_up_queue;
  const bool giving_up = given_up != given_up_reported_;
  if (giving_up && !was_giving_up_) {
    log(LogLevel::kError, "scans given up waiting for IMU data: " + std::to_string(given_up) +
                              " so far (IMU " + seconds_text(s.imu_lag_ns) +
                              " s behind the LiDAR; budget runtime.imu_wait " +
                              seconds_text(from_seconds(cfg.runtime.imu_wait)) + " s)");
  }
  was_giving_up_ = giving_up;
  given_up_reported_ = given_up;
  DiagnosticsContext c;
  c.lidar_model = std::string(links_.lidar_stream.model().name);
  c.imu_source =
      std::string(config::to_string(cfg.imu.source)) + " " + links_.imu_source.describe();
  c.imu_source_values = links_.imu_source.diagnostics();
  c.lidar_receive_error = links_.lidar_failures.failing() ? links_.lidar_failures.last_error() : "";
  c.odometry_subscribers =
      links_.output.publisher().matched_subscribers(publish::Stream::kOdometry);
  c.last_reset = links_.estimator.reset_reason();
  c.ready = ready_;
  c.lidar_stale = lidar_stale;
  c.imu_stale = imu_stale;
  c.giving_up = giving_up;
  c.imu_wait_s = cfg.runtime.imu_wait;
  c.clouds = links_.clouds;
  c.last = links_.output.last_output();
  c.odom_origin = links_.output.odom_origin();
  c.time_offset_est_en = cfg.odometry.extrinsic.time_offset_est_en;
  c.extrinsic_est_en = cfg.odometry.extrinsic.extrinsic_est_en;
  if (cfg.odometry.map.mode != MapMode::kOdometry) {
    c.map_mode = config::to_string(cfg.odometry.map.mode);
    c.localization = links_.estimator.localization();
    if (const auto slot = links_.output.publisher().pose_requests()) {
      c.pose_requests_received = slot->received();
    }
  }
  const StampNs stamp = c.last != nullptr ? links_.output
                                                .publish_stamp(c.last->sensor_ns, true,
                                                               c.last->host_minus_sensor_ns, false)
                                                .value_or(0)
                                          : 0;
  (void)links_.output.publisher().publish_diagnostics(stamp, diagnostic_entries(s, c));
}

}  // namespace liod::app
