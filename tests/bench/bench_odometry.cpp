// Per-scan cost of liod::Odometry::process end to end: a short OS1-64 1024x10 street drive
// simulated in-process once (liod::sim::Simulation), the first kWarmupScans bundles build the
// map, then every benchmark iteration processes the next bundle. When the sequence runs out the
// estimator is rebuilt and warmed up again with the timer paused. The argument is
// update.num_threads; the estimator runs on a runtime::ThreadExecutor as in the daemon (a pool
// thread per residual chunk beyond the caller's, a lane thread for the map's rebuilds). Counters
// give the mean stage breakdown (OdometryResult::timing) per timed scan [ms]. The second
// argument switches the moving-object handling (update.robust_scale, mapping.insert_max_residual,
// mapping.carve_misses) on (the defaults) or off. BM_OdometryProcessScanBy runs the defaults
// (one thread, moving-object handling on) per LiDAR (OS1-64 1024x10 with
// preprocess.point_filter_num 4, or OS1-128 2048x10 with 8, as config/ouster.yaml sets and
// advises) and map structure
// (mapping.map_structure): the rows of issue 16's table.

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <vector>

#include "liod/core/odometry.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/sim/simulation.hpp"

namespace {

using liod::Odometry;
using liod::OdometryResult;
using liod::ScanBundle;

/// Motion simulated after the rest period [s]; 10 Hz sweeps.
constexpr double kDriveDuration_s = 5.0;
/// At rest before driving [s] (the IMU initialiser's window is 1 s).
constexpr double kRest_s = 1.5;
/// Bundles processed before timing starts (initialisation, map seeding, map growth).
constexpr std::size_t kWarmupScans = 25;

liod::StampNs steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// The LiDARs of the benchmarks.
enum class Lidar { kOs1_64, kOs1_128 };

/// The simulated bundles, fed through the synchronizer as liod-replay does.
std::vector<ScanBundle> simulate_bundles(Lidar lidar) {
  liod::sim::SimulationConfig c;
  c.seed = 3;
  c.scene = liod::sim::SceneKind::kStreet;
  c.motion.kind = liod::sim::MotionKind::kDrive;
  c.motion.seed = 3;
  c.motion.duration_s = kDriveDuration_s;
  c.rest_s = kRest_s;
  c.lidar = lidar == Lidar::kOs1_64 ? "OS1-64" : "OS1-128";
  c.lidar_mode = lidar == Lidar::kOs1_64 ? "1024x10" : "2048x10";
  c.noise.dropout_probability = 0.005;
  c.T_imu_lidar = Eigen::Isometry3d::Identity();
  c.T_imu_lidar.translation() = Eigen::Vector3d(0.0, 0.0, 0.1);
  auto sim = liod::sim::Simulation::create(c);
  std::vector<ScanBundle> out;
  if (!sim) {
    std::fprintf(stderr, "bench_odometry: simulation failed: %s\n", sim.error().c_str());
    return out;
  }
  const std::vector<liod::ImuSample>& imu = sim->imu().samples;
  liod::ScanImuSynchronizer sync;
  ScanBundle bundle;
  std::size_t next_imu = 0;
  for (std::size_t k = 0; k < sim->lidar().num_sweeps(); ++k) {
    liod::LidarScan scan = sim->lidar().sweep(k);
    while (next_imu < imu.size() && imu[next_imu].stamp_ns <= scan.end_ns) {
      sync.push_imu(imu[next_imu++]);
    }
    if (next_imu < imu.size()) sync.push_imu(imu[next_imu++]);
    sync.push_scan(std::move(scan));
    while (sync.pop(bundle)) out.push_back(bundle);
  }
  while (next_imu < imu.size()) sync.push_imu(imu[next_imu++]);
  while (sync.pop(bundle)) out.push_back(bundle);
  return out;
}

const std::vector<ScanBundle>& bundles(Lidar lidar = Lidar::kOs1_64) {
  if (lidar == Lidar::kOs1_128) {
    static const std::vector<ScanBundle> b128 = simulate_bundles(Lidar::kOs1_128);
    return b128;
  }
  static const std::vector<ScanBundle> b64 = simulate_bundles(Lidar::kOs1_64);
  return b64;
}

/// The estimator's config: liod-sim's extrinsic, `num_threads` residual chunks; without
/// `dynamic`, the moving-object handling off (robust weights, insert gate, carving).
liod::OdometryConfig odometry_config(int num_threads, bool dynamic) {
  liod::OdometryConfig c;
  c.extrinsic.extrinsic_T = Eigen::Vector3d(0.0, 0.0, 0.1);
  c.update.num_threads = num_threads;
  if (!dynamic) {
    c.update.robust_scale = 0.0;
    c.map.insert_max_residual = 0.0;
    c.map.carve_misses = 0;
  }
  return c;
}

/// A fresh estimator on `executor` after the warm-up bundles.
std::optional<Odometry> warmed_up_odometry(const liod::OdometryConfig& c, liod::Executor& executor,
                                           const std::vector<ScanBundle>& b) {
  auto odo = Odometry::create(c, &steady_now_ns, executor);
  if (!odo) return std::nullopt;
  for (std::size_t i = 0; i < kWarmupScans && i < b.size(); ++i) odo->process(b[i]);
  return std::move(*odo);
}

/// Times Odometry::process on `b` after the warm-up, with the stage breakdown as counters.
void run_scans(benchmark::State& state, const liod::OdometryConfig& config,
               const std::vector<ScanBundle>& b) {
  if (b.size() <= kWarmupScans) {
    state.SkipWithError("simulation gave too few scans");
    return;
  }
  liod::runtime::ThreadExecutor executor(liod::runtime::ThreadExecutorConfig::for_estimator(
      config.update.num_threads, config.map.background_rebuild));
  std::optional<Odometry> odo = warmed_up_odometry(config, executor, b);
  if (!odo) {
    state.SkipWithError("default odometry config rejected");
    return;
  }
  std::size_t next = kWarmupScans;
  liod::StageTiming sum;
  double points = 0.0;
  double iterations = 0.0;
  double updated = 0.0;
  for (auto _ : state) {
    if (next == b.size()) {
      state.PauseTiming();
      odo.reset();  // before its successor: one estimator at a time on the executor
      odo = warmed_up_odometry(config, executor, b);
      next = kWarmupScans;
      state.ResumeTiming();
    }
    const OdometryResult r = odo->process(b[next++]);
    benchmark::DoNotOptimize(r.state.p_world_imu);
    sum.propagate_ms += r.timing.propagate_ms;
    sum.preprocess_ms += r.timing.preprocess_ms;
    sum.deskew_ms += r.timing.deskew_ms;
    sum.downsample_ms += r.timing.downsample_ms;
    sum.update_ms += r.timing.update_ms;
    sum.map_ms += r.timing.map_ms;
    sum.total_ms += r.timing.total_ms;
    points += static_cast<double>(r.health.points_downsampled);
    iterations += r.health.iterations;
    updated += r.health.status == liod::OdometryStatus::kTracking ||
                       r.health.status == liod::OdometryStatus::kDegenerate
                   ? 1.0
                   : 0.0;
  }
  const auto avg = [](double v) {
    return benchmark::Counter(v, benchmark::Counter::kAvgIterations);
  };
  state.counters["propagate_ms"] = avg(sum.propagate_ms);
  state.counters["preprocess_ms"] = avg(sum.preprocess_ms);
  state.counters["deskew_ms"] = avg(sum.deskew_ms);
  state.counters["downsample_ms"] = avg(sum.downsample_ms);
  state.counters["update_ms"] = avg(sum.update_ms);
  state.counters["map_ms"] = avg(sum.map_ms);
  state.counters["total_ms"] = avg(sum.total_ms);
  state.counters["points"] = avg(points);
  state.counters["iterations"] = avg(iterations);
  state.counters["updated"] = avg(updated);
  state.counters["map_points"] = static_cast<double>(odo->map_size());
}

void BM_OdometryProcessScan(benchmark::State& state) {
  run_scans(state, odometry_config(static_cast<int>(state.range(0)), state.range(1) != 0),
            bundles());
}
BENCHMARK(BM_OdometryProcessScan)
    ->ArgNames({"num_threads", "dynamic"})
    ->ArgsProduct({{1, 2}, {1, 0}})
    ->Unit(benchmark::kMillisecond);

/// Argument 0: beams (64: OS1-64 1024x10 with point_filter_num 4, 128: OS1-128 2048x10 with 8);
/// argument 1: mapping.map_structure (MapStructure's order: 0 ikd_tree, 1 voxel_hash,
/// 2 bucket_kd_tree).
void BM_OdometryProcessScanBy(benchmark::State& state) {
  const Lidar lidar = state.range(0) == 128 ? Lidar::kOs1_128 : Lidar::kOs1_64;
  liod::OdometryConfig config = odometry_config(1, true);
  config.preprocess.point_filter_num = lidar == Lidar::kOs1_128 ? 8 : 4;
  config.map.structure = static_cast<liod::MapStructure>(state.range(1));
  run_scans(state, config, bundles(lidar));
}
BENCHMARK(BM_OdometryProcessScanBy)
    ->ArgNames({"beams", "map"})
    ->ArgsProduct({{64, 128}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond);

}  // namespace
