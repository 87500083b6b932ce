#pragma once
/// @file diagnostics.hpp
/// The daemon's /diagnostics: two statuses, "liod: inputs" (devices, drops by reason, gaps,
/// clock jumps, the IMU source's own values) and "liod: estimator" (state, resets and their
/// reason, the last update's health, latency percentiles, publishing counts), built from a
/// counters snapshot. Every key is a counter of PipelineSnapshot or a fact of the context; the
/// names are the ones liod-replay's stats use for the same counters.
/// Not the hot path (strings): the publisher thread calls it in housekeeping.

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "liod/publish/dds_publisher.hpp"
#include "pipeline.hpp"
#include "pipeline_parts.hpp"

namespace liod::app {

/// What the diagnostics say besides the counters.
struct DiagnosticsContext {
  std::string lidar_model;  ///< hardware_id of the inputs
  std::string imu_source;   ///< "lidar UDP 7503"
  std::vector<std::pair<std::string, std::string>> imu_source_values;
  std::string lidar_receive_error;  ///< the current receive error ("" when receiving)
  std::size_t odometry_subscribers = 0;
  std::string last_reset;  ///< the last reset's reason
  bool ready = false;      ///< both devices delivered data
  bool lidar_stale = false;
  bool imu_stale = false;
  bool giving_up = false;           ///< sweeps given up since the last diagnostics
  double imu_wait_s = 0.0;          ///< runtime.imu_wait
  bool clouds = false;              ///< publish.cloud
  const Output* last = nullptr;     ///< the last scan output published
  bool time_offset_est_en = false;  ///< mapping.time_offset_est_en: report its estimate
  bool extrinsic_est_en = false;    ///< mapping.extrinsic_est_en: report its estimate
  /// The odom frame of last's run (the weak axis is reported in it).
  publish::OdomOrigin odom_origin;
  /// On a prior map (mapping.mode, "" in odometry): the localisation's state and match quality.
  std::string map_mode;
  EstimatorCounters::Localization localization;
  std::uint64_t pose_requests_received = 0;  ///< on initial_pose_topic (the reader's count)
};

std::vector<publish::DiagnosticEntry> diagnostic_entries(const PipelineSnapshot& s,
                                                         const DiagnosticsContext& c);

/// "2.05" for 2'049'000'000 ns.
std::string seconds_text(StampNs ns);

}  // namespace liod::app
