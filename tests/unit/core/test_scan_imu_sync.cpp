// Pairing of sweeps and IMU samples: coverage, waiting, time offset, bad input counted.
#include <gtest/gtest.h>

#include <algorithm>

#include "liod/core/scan_imu_sync.hpp"

namespace liod {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kT0 = 1'700'000'000LL * kNsPerSecond;

ImuSample imu_at(StampNs t) {
  ImuSample s;
  s.stamp_ns = t;
  s.accel_mps2.z() = 9.8;
  return s;
}

LidarScan scan_at(StampNs start, StampNs length = 100 * kMs) {
  LidarScan s;
  s.start_ns = start;
  s.end_ns = start + length - 1;
  s.points.resize(10);
  return s;
}

void check_coverage(const ScanBundle& b, StampNs offset_ns) {
  ASSERT_GE(b.imu.size(), 2U);
  EXPECT_LE(b.imu.front().stamp_ns + offset_ns, b.scan.start_ns);
  EXPECT_GE(b.imu.back().stamp_ns + offset_ns, b.scan.end_ns);
  // Exactly one sample on each side: the second is after the start, the one before last before
  // the end.
  EXPECT_GT(b.imu[1].stamp_ns + offset_ns, b.scan.start_ns);
  EXPECT_LT(b.imu[b.imu.size() - 2].stamp_ns + offset_ns, b.scan.end_ns);
  for (std::size_t i = 1; i < b.imu.size(); ++i)
    EXPECT_GT(b.imu[i].stamp_ns, b.imu[i - 1].stamp_ns);
}

TEST(ScanImuSync, ReleasesScansOnceImuCoversTheirEnd) {
  ScanImuSynchronizer sync;
  ScanBundle b;
  StampNs t_imu = kT0 - 3 * kMs;
  for (int k = 0; k < 5; ++k) {
    sync.push_scan(scan_at(kT0 + k * 100 * kMs));
    // Not before the IMU passes the scan's end.
    while (t_imu < kT0 + (k + 1) * 100 * kMs - 5 * kMs) {
      sync.push_imu(imu_at(t_imu));
      t_imu += 5 * kMs;
      EXPECT_FALSE(sync.pop(b)) << "scan " << k << " released before IMU covers it";
    }
    // Up to and including the first sample past the scan's end.
    while (t_imu - 5 * kMs < kT0 + (k + 1) * 100 * kMs - 1) {
      sync.push_imu(imu_at(t_imu));
      t_imu += 5 * kMs;
    }
    ASSERT_TRUE(sync.pop(b)) << k;
    EXPECT_EQ(b.scan.start_ns, kT0 + k * 100 * kMs);
    EXPECT_EQ(b.scan.points.size(), 10U);
    EXPECT_FALSE(b.imu_gap);
    check_coverage(b, 0);
    EXPECT_FALSE(sync.pop(b));
  }
  EXPECT_EQ(sync.counters().bundles, 5U);
  EXPECT_EQ(sync.counters().imu_out_of_order, 0U);
}

TEST(ScanImuSync, HonoursTheTimeOffset) {
  SyncConfig cfg;
  cfg.time_offset_s = 0.0125;  // LiDAR clock = IMU clock + 12.5 ms
  ScanImuSynchronizer sync(cfg);
  const StampNs off = 12'500'000;
  for (StampNs t = kT0 - 100 * kMs; t < kT0 + 400 * kMs; t += 5 * kMs) sync.push_imu(imu_at(t));
  for (int k = 0; k < 3; ++k) sync.push_scan(scan_at(kT0 + k * 100 * kMs));
  ScanBundle b;
  int n = 0;
  while (sync.pop(b)) {
    check_coverage(b, off);
    ++n;
  }
  EXPECT_EQ(n, 3);
}

TEST(ScanImuSync, CountsBadInputAndNeverMisStamps) {
  SyncConfig cfg;
  cfg.max_imu_gap_s = 0.02;
  cfg.max_pending_scans = 2;
  ScanImuSynchronizer sync(cfg);
  ScanBundle b;
  // A scan before any IMU: dropped once IMU arrives, counted.
  sync.push_scan(scan_at(kT0));
  for (StampNs t = kT0 + 50 * kMs; t < kT0 + 260 * kMs; t += 5 * kMs) sync.push_imu(imu_at(t));
  EXPECT_FALSE(sync.pop(b));
  EXPECT_EQ(sync.counters().scans_without_imu, 1U);
  // Out-of-order and duplicate IMU samples are dropped.
  sync.push_imu(imu_at(kT0 + 100 * kMs));
  sync.push_imu(imu_at(kT0 + 255 * kMs));
  EXPECT_EQ(sync.counters().imu_out_of_order, 2U);
  // A scan overlapping the previous one is dropped.
  sync.push_scan(scan_at(kT0 + 100 * kMs));
  sync.push_scan(scan_at(kT0 + 150 * kMs));
  EXPECT_EQ(sync.counters().scans_out_of_order, 1U);
  ASSERT_TRUE(sync.pop(b));
  check_coverage(b, 0);
  // An IMU gap inside the next scan is flagged on the bundle.
  for (StampNs t = kT0 + 260 * kMs; t < kT0 + 300 * kMs; t += 5 * kMs) sync.push_imu(imu_at(t));
  for (StampNs t = kT0 + 350 * kMs; t < kT0 + 420 * kMs; t += 5 * kMs) sync.push_imu(imu_at(t));
  EXPECT_EQ(sync.counters().imu_gaps, 1U);
  sync.push_scan(scan_at(kT0 + 200 * kMs, 200 * kMs));
  ASSERT_TRUE(sync.pop(b));
  EXPECT_TRUE(b.imu_gap);
  check_coverage(b, 0);
  // Too many scans waiting for IMU: the oldest goes, counted.
  for (int k = 0; k < 4; ++k) sync.push_scan(scan_at(kT0 + (5 + k) * 100 * kMs));
  EXPECT_EQ(sync.counters().scans_dropped_waiting, 2U);
  EXPECT_EQ(sync.pending_scans(), 2U);
  // Buffers come back for reuse.
  std::vector<LidarPoint> buf;
  EXPECT_TRUE(sync.recycle(buf));
  EXPECT_TRUE(buf.empty());
  EXPECT_GE(buf.capacity(), 10U);
  sync.reset();
  EXPECT_EQ(sync.pending_scans(), 0U);
  EXPECT_FALSE(sync.pop(b));
}

// An IMU stream that lags the LiDAR by less than the latency budget costs latency only: every
// sweep is released once the IMU reaches it (with the old bound of 4 waiting sweeps, a 0.5 s lag
// at 10 Hz lost every sweep). One that lags by more gives sweeps up, counted with the reason.
void feed_lagging(ScanImuSynchronizer& sync, StampNs lag_ns, int sweeps, int& released,
                  StampNs& max_lag_ns) {
  ScanBundle b;
  StampNs t_imu = kT0 - 10 * kMs;
  for (int k = 0; k < sweeps; ++k) {
    const StampNs now = kT0 + (k + 1) * 100 * kMs;  // the sweep's end arrives now
    sync.push_scan(scan_at(kT0 + k * 100 * kMs));
    // The IMU samples that have arrived by now: those stamped up to now - lag.
    for (; t_imu <= now - lag_ns; t_imu += 5 * kMs) sync.push_imu(imu_at(t_imu));
    max_lag_ns = std::max(max_lag_ns, sync.imu_lag_ns());
    while (sync.pop(b)) {
      check_coverage(b, 0);
      ++released;
    }
  }
}

TEST(ScanImuSync, ImuLagWithinTheBudgetCostsNoSweeps) {
  SyncConfig cfg;
  cfg.max_wait_s = 1.0;
  ScanImuSynchronizer sync(cfg);
  int released = 0;
  StampNs max_lag = 0;
  feed_lagging(sync, 500 * kMs, 40, released, max_lag);
  // All but the sweeps the IMU has not reached yet (the last 0.5 s).
  EXPECT_GE(released, 40 - 6);
  EXPECT_EQ(sync.counters().scans_given_up_imu_late, 0U);
  EXPECT_EQ(sync.counters().scans_dropped_waiting, 0U);
  EXPECT_NEAR(static_cast<double>(max_lag), 500.0 * kMs, 10.0 * kMs);
}

TEST(ScanImuSync, ImuLagBeyondTheBudgetGivesSweepsUpCounted) {
  SyncConfig cfg;
  cfg.max_wait_s = 0.3;
  ScanImuSynchronizer sync(cfg);
  int released = 0;
  StampNs max_lag = 0;
  feed_lagging(sync, 500 * kMs, 40, released, max_lag);
  // Each sweep waits 0.3 s at most: none is ever reached by the IMU in time.
  EXPECT_EQ(released, 0);
  EXPECT_GE(sync.counters().scans_given_up_imu_late, 40U - 5U);
  EXPECT_EQ(sync.counters().scans_dropped_waiting, 0U);
  EXPECT_LE(sync.pending_scans(), 5U);
}

}  // namespace
}  // namespace liod
