#pragma once
/// @file sim_bundles.hpp
/// Test helper: a simulated sequence's sweeps and IMU samples paired into ScanBundles, fed to the
/// synchronizer in arrival order as liod-replay does (the IMU samples up to each sweep's end and
/// one more, then the sweep).

#include <atomic>
#include <functional>
#include <thread>
#include <utility>
#include <vector>

#include "liod/core/scan_bundle.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/sim/simulation.hpp"

namespace liod::test_support {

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
