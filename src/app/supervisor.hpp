#pragma once
/// @file supervisor.hpp
/// The publisher thread's housekeeping between its DDS writes: what the operator and systemd
/// are told. Device errors and LiDAR receive-failure episodes, resets and input stalls are
/// logged once per event (with their end); READY=1 when both devices deliver, STATUS= once a
/// second, WATCHDOG=1 while the estimator makes progress or waits with nothing queued (withheld
/// when it hangs), /diagnostics every publish.diagnostics_period.
/// Not the hot path (strings): tick() runs inside a housekeeping scope. One thread.

#include <cstdint>
#include <functional>
#include <string>

#include "imu_source.hpp"
#include "liod/config/config.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/runtime/failure_episodes.hpp"
#include "output_stage.hpp"
#include "pipeline.hpp"
#include "pipeline_parts.hpp"

namespace liod::app {

/// What the supervisor reads (the other threads' counters) and where it reports.
struct SupervisorLinks {
  const config::LiodConfig& cfg;
  const PipelineHooks& hooks;
  const drivers::sensor::LidarStream& lidar_stream;
  const LidarThreadCounters& lidar;
  const runtime::FailureEpisodes& lidar_failures;
  const ImuThreadCounters& imu;
  const ImuSource& imu_source;
  const EstimatorCounters& estimator;
  OutputStage& output;
  bool clouds = false;  ///< publish.cloud
  std::function<PipelineSnapshot()> snapshot;
};

class Supervisor {
 public:
  /// `now_ns`: the steady clock at start (stall and watchdog grace periods count from it).
  Supervisor(const SupervisorLinks& links, StampNs now_ns);

  /// One round at `now_ns` (steady clock).
  void tick(StampNs now_ns);
  /// The last samples acknowledged (bounded wait), STOPPING=1.
  void stopping();

 private:
  void log(LogLevel level, const std::string& text) const;
  void notify(const std::string& text) const;
  void report_events();
  void report_lidar_failures();
  void report_stalls(bool lidar_stale, bool imu_stale);
  void feed_watchdog(StampNs now_ns);
  void publish_status();
  void publish_diagnostics(bool lidar_stale, bool imu_stale);

  SupervisorLinks links_;
  StampNs started_ns_;
  StampNs period_ns_;         // publish.diagnostics_period
  StampNs stall_ns_;          // runtime.watchdog_stall
  StampNs input_timeout_ns_;  // runtime.input_timeout
  StampNs next_diag_ns_;
  StampNs next_status_ns_;
  StampNs next_watchdog_ns_;
  bool ready_ = false;
  bool warned_lidar_ = false;
  bool warned_imu_ = false;
  std::uint64_t imu_errors_seen_ = 0;
  std::uint64_t resets_logged_ = 0;
  std::uint64_t given_up_reported_ = 0;  // scans given up at the last diagnostics
  bool was_giving_up_ = false;
  std::uint64_t lidar_episodes_logged_ = 0;
  bool lidar_failure_open_ = false;  // an episode logged, its end not yet
};

}  // namespace liod::app
