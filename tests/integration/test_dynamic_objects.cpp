// Moving objects on a simulated street drive (test-only agents, moving_agents.hpp): with the
// robust weights, the insert gate and free-space carving (the defaults) the pose is not pulled
// and the agents do not stay in the map; with all three off they are, for comparison. Scored
// against the same drive without agents.
#include <gtest/gtest.h>

#include <cstdio>
#include <expected>
#include <string>
#include <vector>

#include "liod/core/odometry.hpp"
#include "liod/eval/metrics.hpp"
#include "liod/sim/simulation.hpp"
#include "moving_agents.hpp"
#include "sim_bundles.hpp"

namespace liod {
namespace {

const Eigen::Vector3d& kLidarInImu_m = test_support::kSimLidarInImu_m;
/// The street's ground lies this far below the IMU path (scene_generator.cpp).
constexpr double kGroundBelowPath_m = 1.8;
constexpr int kAgents = 16;

sim::SimulationConfig drive_config() {
  return test_support::sim_config(sim::SceneKind::kStreet, sim::MotionKind::kDrive, 14.0, 17);
}

OdometryConfig odometry_config(bool dynamic_handling) {
  OdometryConfig c;
  c.extrinsic.extrinsic_T = kLidarInImu_m;
  c.preprocess.point_filter_num = 2;  // 512 columns: the density sim-os1-64.yaml keeps of 1024
  if (!dynamic_handling) {
    c.update.robust_scale = 0.0;
    c.map.insert_max_residual = 0.0;
    c.map.carve_misses = 0;
  }
  return c;
}

struct Outcome {
  double ate_m = 0.0;
  std::size_t in_agent_volume = 0;  ///< final map points inside an agent's path (padded)
  /// Of them, those where no agent was during the last second (not the agents still in view).
  std::size_t stale = 0;
  std::size_t carved = 0;
  std::size_t not_inserted = 0;
};

Outcome run(const sim::Simulation& s, const std::vector<ScanBundle>& bundles,
            const test_support::MovingAgents& agents, bool dynamic_handling) {
  Outcome out;
  auto odo = Odometry::create(odometry_config(dynamic_handling));
  EXPECT_TRUE(odo.has_value());
  if (!odo) return out;
  std::vector<StampedPose> poses;
  for (const ScanBundle& b : bundles) {
    const OdometryResult r = odo->process(b);
    out.carved += r.health.map_points_carved;
    out.not_inserted += r.health.points_not_inserted;
    if (!r.has_pose || r.health.status == OdometryStatus::kSkipped) continue;
    StampedPose p;
    p.stamp_ns = r.stamp_ns;
    p.q = Eigen::Quaterniond(r.state.R_world_imu).normalized();
    p.p = r.state.p_world_imu;
    poses.push_back(p);
  }
  auto ev = eval::evaluate(s.ground_truth(), poses);
  EXPECT_TRUE(ev.has_value());
  if (ev) out.ate_m = ev->ate_m.rmse;
  // Map points where an agent was at some time (every 50 ms), padded by 15 cm. The estimate's
  // world is the truth's at the start (both at the IMU's initial pose, yaw 0) up to the drift.
  std::vector<Eigen::Vector3f> map;
  odo->map_points(map);
  struct Placed {
    const test_support::Agent* a;
    test_support::AgentPose p;
    bool recent;  ///< within the last second of the sequence
  };
  std::vector<Placed> placed;
  const StampNs t0 = s.ground_truth().front().stamp_ns;
  const StampNs t1 = s.ground_truth().back().stamp_ns;
  for (StampNs t = t0; t <= t1; t += from_seconds(0.05)) {
    for (const test_support::Agent& a : agents.agents()) {
      placed.push_back({&a, agents.pose(a, t), t > t1 - from_seconds(1.0)});
    }
  }
  for (const Eigen::Vector3f& m : map) {
    const Eigen::Vector3d w = m.cast<double>();
    bool inside = false;
    bool recent = false;
    for (const Placed& pl : placed) {
      if ((w - pl.p.centre).squaredNorm() > 9.0) continue;
      const Eigen::Vector3d q =
          Eigen::AngleAxisd(-pl.p.yaw, Eigen::Vector3d::UnitZ()) * (w - pl.p.centre);
      if ((q.cwiseAbs().array() <= pl.a->half.array() + 0.15).all()) {
        inside = true;
        recent = recent || pl.recent;
      }
    }
    if (inside) ++out.in_agent_volume;
    if (inside && !recent) ++out.stale;
  }
  return out;
}

TEST(DynamicObjects, AgentsDoNotPullThePoseNorStayInTheMap) {
  auto sim_or = sim::Simulation::create(drive_config());
  ASSERT_TRUE(sim_or.has_value()) << sim_or.error();
  const sim::Simulation& s = *sim_or;
  test_support::MovingAgents agents(s, kGroundBelowPath_m);
  agents.add_random(kAgents, 23);
  std::atomic<std::size_t> agent_points{0};
  const std::vector<ScanBundle> clean = test_support::simulate_bundles(s, true).bundles;
  const std::vector<ScanBundle> busy =
      test_support::simulate_bundles(s, true, [&](LidarScan& scan) {
        agent_points += agents.apply(scan);
      }).bundles;
  std::size_t total_points = 0;
  for (const ScanBundle& b : busy) total_points += b.scan.points.size();
  std::printf("%d agents: %zu of %zu returns (%.1f %%) on agents, %zu sweeps\n", kAgents,
              agent_points.load(), total_points,
              100.0 * static_cast<double>(agent_points.load()) / static_cast<double>(total_points),
              busy.size());
  ASSERT_GT(agent_points.load(), total_points / 100);  // the agents are really seen

  const Outcome clean_on = run(s, clean, agents, true);
  const Outcome clean_off = run(s, clean, agents, false);
  const Outcome busy_on = run(s, busy, agents, true);
  const Outcome busy_off = run(s, busy, agents, false);
  auto print = [](const char* name, const Outcome& r) {
    std::printf(
        "%-22s ATE %.4f m, map points in agent paths %zu (%zu not in the last second's),"
        " carved %zu, not inserted %zu\n",
        name, r.ate_m, r.in_agent_volume, r.stale, r.carved, r.not_inserted);
  };
  print("no agents, default", clean_on);
  print("no agents, all off", clean_off);
  print("agents, default", busy_on);
  print("agents, all off", busy_off);
  // Static points inside the padded agent paths (kerb-side parked cars, the ground under a
  // low agent) are in both runs; the agents' own points are the excess.
  const long ghost_on =
      static_cast<long>(busy_on.in_agent_volume) - static_cast<long>(clean_on.in_agent_volume);
  const long ghost_off =
      static_cast<long>(busy_off.in_agent_volume) - static_cast<long>(clean_off.in_agent_volume);
  const long stale_on = static_cast<long>(busy_on.stale) - static_cast<long>(clean_on.stale);
  const long stale_off = static_cast<long>(busy_off.stale) - static_cast<long>(clean_off.stale);
  std::printf(
      "agent points left in the map: %ld with the defaults, %ld with all off; of agents "
      "gone for 1 s: %ld, %ld\n",
      ghost_on, ghost_off, stale_on, stale_off);
  // The pose: within 1.5x of the same drive without agents (the target), and no worse
  // than without the defaults.
  EXPECT_LT(busy_on.ate_m, 1.5 * clean_on.ate_m);
  EXPECT_LE(busy_on.ate_m, busy_off.ate_m);
  // The map: measured 330 agent points left of 1328 (284 of 1277 of agents gone for a second);
  // the rest were seen only beyond mapping.carve_range, along the road with nothing behind them
  // but sky, or are low parts within carve_margin of the ground at range. Not yet none.
  EXPECT_LT(ghost_on, ghost_off / 3);
  EXPECT_LT(stale_on, stale_off / 3);
}

}  // namespace
}  // namespace liod
