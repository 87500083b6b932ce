// LiveOdometry: the live policy (continuity checks, LiDAR-gap bridging, resets, counters) on a
// sequence simulated in-process, fed as records in arrival order with receive times derived from
// the sensor time (no wall clock). Each fault is made by editing the records: dropping some,
// moving their stamps, or delaying their receive times.
#include <gtest/gtest.h>

#include <cstdlib>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "integration/sim_bundles.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/sim/simulation.hpp"

namespace liod {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kS = kNsPerSecond;
/// The host clock's reading when the sequence starts; the IMU arrives 1 ms, a sweep 2 ms after
/// its (true) stamp.
constexpr StampNs kHostStartNs = 1'000 * kS;
constexpr StampNs kImuDelayNs = 1 * kMs;
constexpr StampNs kScanDelayNs = 2 * kMs;
/// The fault scenarios start at this time into the sequence (the 2 s rest and 4 s of driving).
constexpr StampNs kFaultAtNs = 6 * kS;

/// One record in arrival order: an IMU sample or a sweep (an index into the simulated sweeps).
struct Record {
  bool is_imu = true;
  ImuSample imu;
  std::size_t scan = 0;
  StampNs shift_ns = 0;  ///< added to the record's sensor stamps (a clock jump)
  StampNs t_ns = 0;      ///< true time since the start of the sequence
  StampNs received_ns = 0;
};

/// The simulated street drive (2 s rest, 10 s drive, OS1-64 512x10 at 10 Hz, IMU at 200 Hz) and
/// its records in arrival order: the IMU samples up to a sweep's end and one more, then the sweep
/// (as liod-replay and the daemon see them).
struct Sequence {
  std::vector<LidarScan> scans;
  std::vector<Record> records;
  StampNs start_ns = 0;
};

const Sequence& sequence() {
  static const Sequence seq = [] {
    sim::SimulationConfig c;
    c.seed = 5;
    c.scene = sim::SceneKind::kStreet;
    c.motion.kind = sim::MotionKind::kDrive;
    c.motion.seed = 5;
    c.motion.duration_s = 10.0;
    c.rest_s = 2.0;
    c.lidar = "OS1-64";
    c.lidar_mode = "512x10";
    c.T_imu_lidar = Eigen::Isometry3d::Identity();
    c.T_imu_lidar.translation() = Eigen::Vector3d(0.0, 0.0, 0.1);
    auto s = sim::Simulation::create(c);
    EXPECT_TRUE(s.has_value()) << s.error();
    Sequence out;
    if (!s) return out;
    out.start_ns = c.start_ns;
    out.scans = test_support::simulate_sweeps(*s);
    const std::vector<ImuSample>& imu = s->imu().samples;
    std::size_t next_imu = 0;
    auto push_imu = [&] {
      Record r;
      r.imu = imu[next_imu++];
      r.t_ns = r.imu.stamp_ns - out.start_ns;
      r.received_ns = kHostStartNs + r.t_ns + kImuDelayNs;
      out.records.push_back(r);
    };
    for (std::size_t k = 0; k < out.scans.size(); ++k) {
      while (next_imu < imu.size() && imu[next_imu].stamp_ns <= out.scans[k].end_ns) push_imu();
      if (next_imu < imu.size()) push_imu();
      Record r;
      r.is_imu = false;
      r.scan = k;
      r.t_ns = out.scans[k].end_ns - out.start_ns;
      r.received_ns = kHostStartNs + r.t_ns + kScanDelayNs;
      out.records.push_back(r);
    }
    while (next_imu < imu.size()) push_imu();
    return out;
  }();
  return seq;
}

/// What a run gave.
struct Outcome {
  LiveCounters counters;
  std::vector<std::string> resets;  ///< the reasons, in order
  std::vector<OdometryStatus> statuses;
  std::vector<Eigen::Vector3d> positions;  ///< of every pose (on_pose)
  std::size_t poses_with_wrong_receive_time = 0;
  int rare_depth = 0;  ///< on_rare_event_begin minus end at the end (0: balanced)
  [[nodiscard]] OdometryStatus last_status() const {
    return statuses.empty() ? OdometryStatus::kInitializing : statuses.back();
  }
  [[nodiscard]] bool tracking_at_end() const {
    return last_status() == OdometryStatus::kTracking ||
           last_status() == OdometryStatus::kDegenerate;
  }
};

class RecordingSink final : public LiveOdometrySink {
 public:
  explicit RecordingSink(Outcome& out, const std::vector<StampNs>& received_by_end)
      : out_(out), received_by_end_(received_by_end) {}
  void on_pose(const OdometryResult& early, StampNs received_ns) override {
    out_.positions.push_back(early.state.p_world_imu);
    bool found = false;
    for (std::size_t i = 0; i + 1 < received_by_end_.size(); i += 2) {
      if (received_by_end_[i] == early.stamp_ns) found = received_by_end_[i + 1] == received_ns;
    }
    if (!found) ++out_.poses_with_wrong_receive_time;
  }
  void on_scan(const OdometryResult& result) override {
    out_.statuses.push_back(result.health.status);
  }
  void on_reset(std::string_view reason) override { out_.resets.emplace_back(reason); }
  void on_rare_event_begin() override { ++out_.rare_depth; }
  void on_rare_event_end() override { --out_.rare_depth; }

 private:
  Outcome& out_;
  const std::vector<StampNs>& received_by_end_;
};

OdometryConfig odometry_config() {
  OdometryConfig c;
  c.extrinsic.extrinsic_T = Eigen::Vector3d(0.0, 0.0, 0.1);
  c.map.deterministic_rebuild = true;
  return c;
}

/// Feeds the sequence's records, edited by `edit` (false: the record is lost), to a LiveOdometry.
/// `edit_points` may change a sweep's points (e.g. move them away from everything mapped).
Outcome run(const std::function<bool(Record&)>& edit, const LiveOdometryConfig& config = {},
            const std::function<void(const Record&, LidarScan&)>& edit_points = {}) {
  const Sequence& seq = sequence();
  auto odo = Odometry::create(odometry_config());
  EXPECT_TRUE(odo.has_value()) << odo.error();
  Outcome out;
  if (!odo) return out;
  LiveOdometry live(config, std::move(*odo));
  std::vector<StampNs> received_by_end;  // pairs: sweep end, its receive time
  RecordingSink sink(out, received_by_end);
  LidarScan scan;
  for (Record r : seq.records) {
    if (!edit(r)) continue;
    if (r.is_imu) {
      r.imu.stamp_ns += r.shift_ns;
      live.push_imu(r.imu, r.received_ns, sink);
      continue;
    }
    const LidarScan& sweep = seq.scans[r.scan];
    scan.start_ns = sweep.start_ns + r.shift_ns;
    scan.end_ns = sweep.end_ns + r.shift_ns;
    scan.points.assign(sweep.points.begin(), sweep.points.end());
    if (edit_points) edit_points(r, scan);
    received_by_end.push_back(scan.end_ns);
    received_by_end.push_back(r.received_ns);
    live.push_scan(scan, r.received_ns, sink);
    EXPECT_TRUE(scan.points.empty());
    live.process_ready(sink);
  }
  live.process_ready(sink);
  out.counters = live.counters();
  EXPECT_EQ(live.last_reset_reason(), out.resets.empty() ? std::string() : out.resets.back());
  return out;
}

/// The number in a reason such as "IMU gap of 2.01 s" (after `prefix`).
double amount_s(const std::string& reason, const std::string& prefix) {
  if (reason.rfind(prefix, 0) != 0) return std::numeric_limits<double>::quiet_NaN();
  return std::atof(reason.c_str() + prefix.size());
}

/// The sensor clock steps by step_ns after the first sweep that ends after kFaultAtNs (both
/// streams: they share the sensor's clock); without receive_times every receive time is 0.
std::function<bool(Record&)> step_after_fault(StampNs step_ns, bool receive_times = true) {
  return [step_ns, receive_times, stepped = false](Record& r) mutable {
    if (stepped) r.shift_ns = step_ns;
    if (!r.is_imu && r.t_ns >= kFaultAtNs) stepped = true;
    if (!receive_times) r.received_ns = 0;
    return true;
  };
}

bool in_window(const Record& r, StampNs begin_ns, StampNs end_ns) {
  return r.t_ns >= begin_ns && r.t_ns < end_ns;
}

TEST(LiveOdometry, CleanStreamTracksWithoutResetsAndCountsEveryScan) {
  const Outcome o = run([](Record&) { return true; });
  const std::size_t sweeps = sequence().scans.size();
  ASSERT_GE(sweeps, 115U);
  EXPECT_EQ(o.counters.resets, 0U);
  EXPECT_EQ(o.counters.clock_jumps, 0U);
  EXPECT_EQ(o.counters.imu_gaps, 0U);
  EXPECT_EQ(o.counters.lidar_gaps, 0U);
  EXPECT_EQ(o.counters.lidar_gaps_bridged, 0U);
  EXPECT_EQ(o.counters.scans, sweeps);
  EXPECT_GE(o.counters.scans_processed, sweeps - 1);
  EXPECT_EQ(o.counters.scans_processed, o.statuses.size());
  std::uint64_t by_status = 0;
  for (const std::uint64_t n : o.counters.status_counts) by_status += n;
  EXPECT_EQ(by_status, o.counters.scans_processed);
  EXPECT_EQ(o.counters.sync.scans_given_up_imu_late, 0U);
  EXPECT_EQ(o.counters.sync.scans_without_imu + o.counters.sync.scans_out_of_order, 0U);
  EXPECT_EQ(o.counters.imu_lag_ns, 0);
  EXPECT_TRUE(o.tracking_at_end());
  EXPECT_GT(o.positions.size(), sweeps - 20);
  EXPECT_EQ(o.poses_with_wrong_receive_time, 0U);
  EXPECT_EQ(o.rare_depth, 0);
}

TEST(LiveOdometry, SameResultWithoutReceiveTimes) {
  // Receive time 0 (unknown, e.g. a simulator directory) changes nothing on a clean stream.
  const Outcome with = run([](Record&) { return true; });
  const Outcome without = run([](Record& r) {
    r.received_ns = 0;
    return true;
  });
  ASSERT_EQ(with.positions.size(), without.positions.size());
  for (std::size_t i = 0; i < with.positions.size(); ++i) {
    EXPECT_EQ(with.positions[i], without.positions[i]) << i;
  }
  EXPECT_EQ(without.counters.resets, 0U);
}

TEST(LiveOdometry, LidarOutageIsBridgedWithoutReset) {
  // No sweeps for 2 s (the IMU goes on): one gap, carried across by a bridging sweep.
  const Outcome o =
      run([](Record& r) { return r.is_imu || !in_window(r, kFaultAtNs, kFaultAtNs + 2 * kS); });
  EXPECT_EQ(o.counters.lidar_gaps, 1U);
  EXPECT_NEAR(to_seconds(o.counters.last_lidar_gap_ns), 2.0, 0.15);
  EXPECT_EQ(o.counters.lidar_gaps_bridged, 1U);
  EXPECT_EQ(o.counters.resets, 0U) << (o.resets.empty() ? "" : o.resets.front());
  EXPECT_EQ(o.counters.clock_jumps, 0U);
  EXPECT_TRUE(o.tracking_at_end());
  EXPECT_EQ(o.rare_depth, 0);
}

TEST(LiveOdometry, LidarOutageLongerThanTheLimitReinitialises) {
  const Outcome o = run([](Record& r) {
    return r.is_imu || !in_window(r, kFaultAtNs - 2 * kS, kFaultAtNs + 2 * kS);
  });
  EXPECT_EQ(o.counters.lidar_gaps, 1U);
  EXPECT_EQ(o.counters.lidar_gaps_bridged, 0U);
  ASSERT_EQ(o.resets.size(), 1U);
  EXPECT_EQ(o.counters.resets, 1U);
  EXPECT_NEAR(amount_s(o.resets[0], "LiDAR gap of "), 4.0, 0.15) << o.resets[0];
  EXPECT_NE(o.resets[0].find(" s (runtime.lidar_gap 3.00 s)"), std::string::npos) << o.resets[0];
  EXPECT_EQ(o.rare_depth, 0);
}

/// Sweeps of [kFaultAtNs, kFaultAtNs + 1.5 s) whose points lie 60 m above anything mapped: the
/// estimate has lost the map.
void lose_the_map(const Record& r, LidarScan& scan) {
  if (!in_window(r, kFaultAtNs, kFaultAtNs + 3 * kS / 2)) return;
  for (LidarPoint& p : scan.points) p.z += 60.0F;
}

TEST(LiveOdometry, LostMapReinitialisesAfterTheTimeoutAndTracksAgain) {
  const Outcome o = run([](Record&) { return true; }, {}, lose_the_map);
  ASSERT_EQ(o.resets.size(), 1U);
  EXPECT_EQ(o.counters.resets, 1U);
  EXPECT_EQ(o.counters.lost, 1U);
  // Skipped from the first moved sweep until just over the 1 s default.
  EXPECT_NEAR(amount_s(o.resets[0], "lost: no scan matched the map for "), 1.05, 0.11)
      << o.resets[0];
  EXPECT_NE(o.resets[0].find("(runtime.lost_timeout 1.00 s)"), std::string::npos) << o.resets[0];
  EXPECT_GE(o.counters.status_counts[static_cast<std::size_t>(OdometryStatus::kSkipped)], 9U);
  EXPECT_TRUE(o.tracking_at_end());
  EXPECT_EQ(o.rare_depth, 0);
}

TEST(LiveOdometry, LostMapWithoutTimeoutSkipsAndNeverResets) {
  LiveOdometryConfig c;
  c.lost_timeout_ns = 0;
  const Outcome o = run([](Record&) { return true; }, c, lose_the_map);
  EXPECT_EQ(o.counters.resets, 0U);
  EXPECT_EQ(o.counters.lost, 0U);
  // The 15 moved sweeps are skipped; the estimate matched the map again afterwards.
  EXPECT_GE(o.counters.status_counts[static_cast<std::size_t>(OdometryStatus::kSkipped)], 14U);
  EXPECT_TRUE(o.tracking_at_end());
}

TEST(LiveOdometry, ImuOutageWithoutFallbackReinitialisesOnce) {
  // No IMU samples for 2 s (the sweeps go on and wait for them, then are given up), with
  // runtime.imu_fallback off.
  LiveOdometryConfig config;
  config.imu_fallback = false;
  const Outcome o =
      run([](Record& r) { return !r.is_imu || !in_window(r, kFaultAtNs, kFaultAtNs + 2 * kS); },
          config);
  ASSERT_EQ(o.resets.size(), 1U);
  EXPECT_EQ(o.counters.resets, 1U);
  EXPECT_NEAR(amount_s(o.resets[0], "IMU gap of "), 2.0, 0.02) << o.resets[0];
  EXPECT_EQ(o.counters.imu_gaps, 1U);
  EXPECT_NEAR(to_seconds(o.counters.last_imu_gap_ns), 2.0, 0.02);
  EXPECT_EQ(o.counters.clock_jumps, 0U);
  EXPECT_EQ(o.counters.lidar_gaps, 0U);
  EXPECT_GT(o.counters.sync.scans_given_up_imu_late, 0U);
  EXPECT_NE(o.last_status(), OdometryStatus::kInitializing);
  EXPECT_EQ(o.rare_depth, 0);
}

TEST(LiveOdometry, SensorClockJumpBackReinitialisesOnce) {
  // From the first sweep after 6 s on, both streams' stamps are 30 s earlier (a sensor reboot, a
  // PTP step).
  const Outcome o = run(step_after_fault(-30 * kS));
  ASSERT_EQ(o.resets.size(), 1U);
  EXPECT_EQ(o.counters.clock_jumps, 1U);
  EXPECT_NE(o.resets[0].find("clock jumped back by "), std::string::npos) << o.resets[0];
  EXPECT_NEAR(amount_s(o.resets[0], "IMU clock jumped back by "), 30.0, 0.05) << o.resets[0];
  EXPECT_EQ(o.counters.imu_gaps + o.counters.lidar_gaps, 0U);
  EXPECT_NE(o.last_status(), OdometryStatus::kInitializing);
  EXPECT_EQ(o.rare_depth, 0);
}

TEST(LiveOdometry, SensorClockJumpAheadIsTold) {
  // The stamps jump 30 s ahead while the data keeps arriving at its pace: a clock jump (the
  // receive times show it), not a 30 s gap.
  const Outcome o = run(step_after_fault(30 * kS));
  ASSERT_EQ(o.resets.size(), 1U);
  EXPECT_EQ(o.counters.clock_jumps, 1U);
  EXPECT_NEAR(amount_s(o.resets[0], "IMU clock jumped ahead by "), 30.0, 0.05) << o.resets[0];
  EXPECT_EQ(o.counters.imu_gaps, 0U);
  // Without receive times the same stamps can only be read as a gap: the IMU's restarts its
  // stream (the IMU fallback), the LiDAR's (longer than runtime.lidar_gap) re-initialises.
  const Outcome unknown = run(step_after_fault(30 * kS, /*receive_times=*/false));
  ASSERT_EQ(unknown.resets.size(), 1U);
  EXPECT_NEAR(amount_s(unknown.resets[0], "LiDAR gap of "), 30.0, 0.15) << unknown.resets[0];
  EXPECT_EQ(unknown.counters.clock_jumps, 0U);
}

TEST(LiveOdometry, ReceiveGapIsBridgedNotAJump) {
  // The process stood still for 2 s: the IMU samples of that time wait in the socket and arrive
  // together at its end, the sweeps of it are lost but the first, which is completed (and
  // received) only at the end. The sweep after the gap then arrives 2 s of sensor time after the
  // one before it but almost at once on the host: still no clock jump.
  const StampNs resume_ns = kHostStartNs + kFaultAtNs + 2 * kS;
  bool kept_one = false;
  const Outcome o = run([&](Record& r) {
    if (!in_window(r, kFaultAtNs, kFaultAtNs + 2 * kS)) return true;
    r.received_ns = resume_ns;
    if (r.is_imu) return true;
    if (kept_one) return false;
    kept_one = true;
    return true;
  });
  EXPECT_EQ(o.counters.clock_jumps, 0U);
  EXPECT_EQ(o.counters.resets, 0U) << (o.resets.empty() ? "" : o.resets.front());
  EXPECT_EQ(o.counters.lidar_gaps, 1U);
  EXPECT_EQ(o.counters.lidar_gaps_bridged, 1U);
  EXPECT_TRUE(o.tracking_at_end());
}

TEST(LiveOdometry, OutOfOrderImuStampsAreDroppedWithoutReset) {
  // Every 50th sample carries a stamp 3 ms before its predecessor's (a corrupted counter).
  std::size_t n = 0;
  StampNs previous_ns = 0;
  const Outcome o = run([&](Record& r) {
    if (!r.is_imu) return true;
    if (++n % 50 == 0) r.imu.stamp_ns = previous_ns - 3 * kMs;
    previous_ns = r.imu.stamp_ns;
    return true;
  });
  EXPECT_EQ(o.counters.sync.imu_out_of_order, n / 50);
  EXPECT_EQ(o.counters.resets, 0U) << (o.resets.empty() ? "" : o.resets.front());
  EXPECT_EQ(o.counters.imu_gaps + o.counters.clock_jumps, 0U);
  EXPECT_TRUE(o.tracking_at_end());
}

TEST(LiveOdometry, OneImuStampFarAheadReinitialisesTwice) {
  // One sample stamped 100 s ahead: its clock "jumped ahead", and the next genuine sample's
  // "jumped back"; each re-initialises (the policy as the daemon has it), then tracking resumes.
  bool done = false;
  const Outcome o = run([&](Record& r) {
    if (r.is_imu && !done && r.t_ns >= kFaultAtNs) {
      r.imu.stamp_ns += 100 * kS;
      done = true;
    }
    return true;
  });
  ASSERT_EQ(o.resets.size(), 2U);
  EXPECT_NEAR(amount_s(o.resets[0], "IMU clock jumped ahead by "), 100.0, 0.05) << o.resets[0];
  EXPECT_NEAR(amount_s(o.resets[1], "IMU clock jumped back by "), 100.0, 0.05) << o.resets[1];
  EXPECT_EQ(o.counters.clock_jumps, 2U);
  EXPECT_NE(o.last_status(), OdometryStatus::kInitializing);
}

TEST(LiveOdometry, ImuOutageGoesLidarOnlyAndBackWithoutReset) {
  // The same 2 s outage with the fallback (the default): LiDAR-only through it, then tight again.
  const Outcome o =
      run([](Record& r) { return !r.is_imu || !in_window(r, kFaultAtNs, kFaultAtNs + 2 * kS); });
  EXPECT_EQ(o.counters.resets, 0U) << (o.resets.empty() ? "" : o.resets.front());
  EXPECT_EQ(o.counters.imu_fallbacks, 1U);
  EXPECT_EQ(o.counters.imu_returns, 1U);
  EXPECT_EQ(o.counters.imu_restarts, 1U);
  EXPECT_EQ(o.counters.imu_gaps, 1U);
  EXPECT_NEAR(to_seconds(o.counters.imu_mode_ns[static_cast<std::size_t>(ImuMode::kLidarOnly)]),
              2.0, 0.25);
  EXPECT_EQ(o.counters.sync.scans_given_up_imu_late, 0U);
  EXPECT_GE(o.counters.sync.scans_lidar_only, 19U);
  EXPECT_EQ(o.counters.imu_mode, ImuMode::kTight);
  EXPECT_TRUE(o.tracking_at_end());
  EXPECT_EQ(o.rare_depth, 0);
}

TEST(LiveOdometry, ImplausibleSamplesAreDroppedAndCounted) {
  std::size_t n = 0;
  const Outcome o = run([&](Record& r) {
    if (r.is_imu && ++n % 40 == 0) r.imu.gyro_radps.x() = std::numeric_limits<double>::quiet_NaN();
    return true;
  });
  EXPECT_EQ(o.counters.imu_implausible, n / 40);
  EXPECT_EQ(o.counters.resets, 0U);
  EXPECT_TRUE(o.tracking_at_end());
}

TEST(LiveOdometry, ImplausibleReadingsAreTold) {
  ImuSample s;
  s.accel_mps2 = Eigen::Vector3d(0.0, 0.0, 9.81);
  EXPECT_TRUE(plausible_imu(s));
  ImuSample nan = s;
  nan.gyro_radps.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(plausible_imu(nan));
  ImuSample huge = s;
  huge.accel_mps2.y() = 1e6;
  EXPECT_FALSE(plausible_imu(huge));
  ImuSample spin = s;
  spin.gyro_radps.z() = -kMaxPlausibleGyro_radps * 1.01;
  EXPECT_FALSE(plausible_imu(spin));
}

}  // namespace
}  // namespace liod
