#pragma once
/// @file sim_bundles.hpp
/// Test helper: a simulated sequence's sweeps and IMU samples paired into ScanBundles, fed to the
/// synchronizer in arrival order as liod-replay does (the IMU samples up to each sweep's end and
/// one more, then the sweep).

#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <utility>
#include <vector>

#include "liod/core/scan_bundle.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/sim/simulation.hpp"

namespace liod::test_support {

/// liod-sim's default mounting: the LiDAR 10 cm above the IMU, axes aligned (config/sim-os1-64.yaml
/// gives the estimator the same extrinsic).
inline const Eigen::Vector3d kSimLidarInImu_m(0.0, 0.0, 0.1);
/// Initial IMU biases of typical MEMS size (liod-sim draws them per seed with sigmas 0.002 rad/s
/// and 0.05 m/s^2), fixed for tests that check the estimated biases.
inline const Eigen::Vector3d kSimGyroBias_radps(0.0015, -0.002, 0.001);
inline const Eigen::Vector3d kSimAccelBias_mps2(0.03, -0.02, 0.04);

/// A sequence as liod-sim makes it by default: `seed` for the scene and the motion, `rest_s` at
/// rest before `duration_s` of motion, 0.5 % of returns lost, the LiDAR kSimLidarInImu_m above the
/// IMU; the IMU biases liod-sim draws (set c.imu.*_bias_initial for fixed ones).
inline sim::SimulationConfig sim_config(sim::SceneKind scene, sim::MotionKind motion,
                                        double duration_s, std::uint64_t seed,
                                        const char* lidar = "OS1-64", const char* mode = "512x10",
                                        double rest_s = 2.0) {
  sim::SimulationConfig c;
  c.seed = seed;
  c.scene = scene;
  c.motion.kind = motion;
  c.motion.seed = seed;
  c.motion.duration_s = duration_s;
  c.rest_s = rest_s;
  c.lidar = lidar;
  c.lidar_mode = mode;
  c.noise.dropout_probability = 0.005;
  c.T_imu_lidar = Eigen::Isometry3d::Identity();
  c.T_imu_lidar.translation() = kSimLidarInImu_m;
  return c;
}

struct SimulatedBundles {
  std::vector<ScanBundle> bundles;
  SyncCounters sync;
};

/// Every sweep of `s`, simulated on two threads (sweeps are independent and deterministic).
/// `edit`, when set, changes each sweep on the simulating threads (it must be thread-safe).
inline std::vector<LidarScan> simulate_sweeps(const sim::Simulation& s,
                                              const std::function<void(LidarScan&)>& edit = {}) {
  const std::size_t n = s.lidar().num_sweeps();
  std::vector<LidarScan> scans(n);
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k = next++; k < n; k = next++) {
      scans[k] = s.lidar().sweep(k);
      if (edit) edit(scans[k]);
    }
  };
  std::thread helper(worker);
  worker();
  helper.join();
  return scans;
}

/// Simulates every sweep (simulate_sweeps) and pairs them with the IMU. With flush_tail the IMU
/// samples after the last sweep are pushed as well, which releases a last sweep still waiting for
/// IMU coverage. `edit`, when set, changes each sweep before it is paired.
inline SimulatedBundles simulate_bundles(const sim::Simulation& s, bool flush_tail,
                                         const std::function<void(LidarScan&)>& edit = {}) {
  std::vector<LidarScan> scans = simulate_sweeps(s, edit);

  SimulatedBundles out;
  const std::vector<ImuSample>& imu = s.imu().samples;
  ScanImuSynchronizer sync;
  ScanBundle bundle;
  std::size_t next_imu = 0;
  for (LidarScan& scan : scans) {
    while (next_imu < imu.size() && imu[next_imu].stamp_ns <= scan.end_ns) {
      sync.push_imu(imu[next_imu++]);
    }
    if (next_imu < imu.size()) sync.push_imu(imu[next_imu++]);
    sync.push_scan(std::move(scan));
    while (sync.pop(bundle)) out.bundles.push_back(bundle);
  }
  if (flush_tail) {
    while (next_imu < imu.size()) sync.push_imu(imu[next_imu++]);
    while (sync.pop(bundle)) out.bundles.push_back(bundle);
  }
  out.sync = sync.counters();
  return out;
}

}  // namespace liod::test_support
