#include "pipeline_parts.hpp"

#include <algorithm>

namespace liod::app {
namespace {

LatencySummary summarize(const runtime::LatencyHistogram& h) {
  LatencySummary s;
  s.count = h.count();
  s.p50_ms = static_cast<double>(h.percentile_ns(0.50)) * 1e-6;
  s.p99_ms = static_cast<double>(h.percentile_ns(0.99)) * 1e-6;
  s.max_ms = static_cast<double>(h.max_ns()) * 1e-6;
  return s;
}

template <typename T>
T get(const std::atomic<T>& a) {
  return a.load(std::memory_order_relaxed);
}

}  // namespace

PipelineSnapshot read_counters(const LidarThreadCounters& lidar, const ImuThreadCounters& imu,
                               const ImuSourceCounters& source, const EstimatorCounters& estimator,
                               const PublisherCounters& publisher) {
  PipelineSnapshot s;
  s.lidar_datagrams = get(lidar.datagrams);
  for (std::size_t i = 0; i < lidar.drops.size(); ++i) s.lidar_drops.count[i] = get(lidar.drops[i]);
  s.scans_received = get(lidar.scans_received);
  s.scans_dropped = get(lidar.scans_dropped);
  s.lidar_filtered_source = get(lidar.filtered_source);
  s.lidar_malformed = get(lidar.malformed);
  s.lidar_late = get(lidar.late);
  s.lidar_kernel_drops = get(lidar.kernel_drops);

  s.imu_datagrams = get(source.packets);
  s.clock_placed = get(source.placed);
  s.clock_unplaced = get(source.unplaced);
  s.imu_filtered_source = get(source.filtered_source);
  s.imu_samples = get(imu.samples);
  s.imu_dropped = get(imu.dropped);
  s.imu_implausible = get(imu.implausible);

  s.resets = estimator.resets.load(std::memory_order_acquire);
  s.scans_given_up_imu_late = get(estimator.sync_imu_late);
  s.scans_given_up_no_imu = get(estimator.sync_no_imu);
  s.scans_given_up_out_of_order = get(estimator.sync_out_of_order);
  s.scans_given_up_queue = get(estimator.sync_queue);
  s.imu_lag_ns = get(estimator.imu_lag_ns);
  s.scans_processed = get(estimator.scans_processed);
  s.map_points_carved = get(estimator.map_points_carved);
  s.points_not_inserted = get(estimator.points_not_inserted);
  s.scans_zero_velocity = get(estimator.scans_zero_velocity);
  for (std::size_t i = 0; i < s.status_counts.size(); ++i) {
    s.status_counts[i] = get(estimator.status_counts[i]);
  }
  s.last_skip_reason = estimator.last_skip_reason.load();
  s.outputs_dropped = get(estimator.outputs_dropped);
  s.clouds_dropped = get(estimator.clouds_dropped);
  s.clouds_truncated = get(estimator.clouds_truncated);
  s.lidar_gaps = get(estimator.lidar_gaps);
  s.last_lidar_gap_ns = get(estimator.last_lidar_gap_ns);
  s.lidar_gaps_bridged = get(estimator.lidar_gaps_bridged);
  s.imu_gaps = get(estimator.imu_gaps);
  s.last_imu_gap_ns = get(estimator.last_imu_gap_ns);
  s.clock_jumps = get(estimator.clock_jumps);
  s.out_of_arrival_order = get(estimator.out_of_arrival_order);
  s.status = get(estimator.status);
  s.imu_mode = get(estimator.imu_mode);
  for (std::size_t i = 0; i < s.imu_mode_ns.size(); ++i)
    s.imu_mode_ns[i] = get(estimator.imu_mode_ns[i]);
  s.imu_fallbacks = get(estimator.imu_fallbacks);
  s.lost = get(estimator.lost);
  s.imu_returns = get(estimator.imu_returns);
  s.scans_lidar_only = get(estimator.sync_lidar_only);
  s.initialized = get(estimator.initialized);

  s.odometry_published = get(publisher.odometry_published);
  s.imu_rate_published = get(publisher.imu_rate_published);
  s.imu_rate_paused = get(publisher.imu_rate_paused);
  s.stamps_unmapped = get(publisher.stamps_unmapped);
  s.clouds_published = get(publisher.clouds_published);
  s.scan_latency = summarize(publisher.scan_latency);
  s.imu_latency = summarize(publisher.imu_latency);
  return s;
}

LatencyBreakdown read_breakdown(const PublisherCounters& publisher) {
  LatencyBreakdown b;
  for (std::size_t i = 0; i < kScanLatencyStages; ++i)
    b.scan[i] = summarize(publisher.scan_stages[i]);
  for (std::size_t i = 0; i < kImuLatencyStages; ++i) b.imu[i] = summarize(publisher.imu_stages[i]);
  b.imu_cover = summarize(publisher.imu_cover);
  b.housekeeping = summarize(publisher.housekeeping);
  return b;
}

void PublisherCounters::add_scan_stages(const Output& o, HostRealNs written_ns) {
  const ScanStages& t = o.stages;
  if (o.received_ns == 0 || t.queued_ns == 0 || t.taken_ns == 0 || t.started_ns == 0) return;
  const std::array<HostRealNs, kScanLatencyStages + 1> at = {
      o.received_ns, t.queued_ns, t.taken_ns, t.started_ns, t.posed_ns, written_ns};
  for (std::size_t i = 0; i < kScanLatencyStages; ++i) scan_stages[i].add(at[i + 1] - at[i]);
  imu_cover.add(std::max<HostRealNs>(0, t.covered_ns - o.received_ns));
}

}  // namespace liod::app
