#pragma once
/// @file moving_agents.hpp
/// Test-only moving objects for a simulated drive (until liod-sim has its own agents): boxes
/// that drive along the ego vehicle's own path, in both directions, beside it, ray-cast into
/// the sweeps after the fact. Each return whose ray (from the LiDAR at the point's own firing
/// time, from the ground truth) meets an agent's box (at that time) before its surface is moved
/// onto the box and counted as an agent point. Rays that returned nothing (sky) are not in a
/// sweep and cannot be turned into agent returns: agents lose the top of their roofs, no more.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <span>
#include <vector>

#include "liod/sim/simulation.hpp"
#include "liod/types/scan.hpp"

namespace liod::test_support {

/// One agent: a box of half extents `half` [m] driving at v_mps along the ego path's arc length
/// (negative: against the ego's direction), `lateral_m` to the left of it, its bottom
/// `clearance_m` above the ground.
struct Agent {
  double s0_m = 0.0;  ///< arc length at the sequence's start [m]
  double v_mps = 0.0;
  double lateral_m = 0.0;
  Eigen::Vector3d half = Eigen::Vector3d(2.2, 0.9, 0.75);
  double clearance_m = 0.25;
};

/// An agent's pose at one time: the box centre and its yaw (world).
struct AgentPose {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double yaw = 0.0;
};

class MovingAgents {
 public:
  /// The ego path from the ground truth (IMU poses), the ground `ground_below_m` below it.
  MovingAgents(const sim::Simulation& sim, double ground_below_m) : sim_(sim) {
    const std::vector<StampedPose> gt = sim.ground_truth();
    start_ns_ = gt.front().stamp_ns;
    for (const StampedPose& p : gt) {
      if (!s_.empty() && (p.p.head<2>() - xy_.back()).norm() < 0.05) continue;
      s_.push_back(s_.empty() ? 0.0 : s_.back() + (p.p.head<2>() - xy_.back()).norm());
      xy_.push_back(p.p.head<2>());
      z_.push_back(p.p.z() - ground_below_m);
    }
  }

  /// `n` agents, seeded: alternately oncoming (left) and same-direction (right) cars at 5-15 m/s,
  /// every fourth a pedestrian on the kerb at 1-2 m/s; spread along the path.
  void add_random(int n, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double length = s_.back();
    for (int i = 0; i < n; ++i) {
      Agent a;
      const double dir = i % 2 == 0 ? -1.0 : 1.0;
      a.s0_m = -20.0 + (length + 40.0) * u(rng);
      if (i % 4 == 3) {
        a.half = Eigen::Vector3d(0.3, 0.3, 0.85);
        a.clearance_m = 0.0;
        a.v_mps = dir * (1.0 + u(rng));
        a.lateral_m = -dir * 5.2;  // on the pavement, between the poles and the facades
      } else {
        a.v_mps = dir * (5.0 + 10.0 * u(rng));
        a.lateral_m = -dir * 1.2;  // oncoming on the left, overtaking on the right
      }
      agents_.push_back(a);
    }
  }

  std::span<const Agent> agents() const { return agents_; }

  AgentPose pose(const Agent& a, StampNs t_ns) const {
    const double s = a.s0_m + a.v_mps * to_seconds(t_ns - start_ns_);
    // The path point at arc length s (linear beyond its ends along the end segments).
    const std::size_t n = s_.size();
    std::size_t i =
        static_cast<std::size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin());
    i = std::clamp<std::size_t>(i, 1, n - 1);
    const double f = (s - s_[i - 1]) / std::max(s_[i] - s_[i - 1], 1e-9);
    const Eigen::Vector2d tangent = (xy_[i] - xy_[i - 1]).normalized();
    const Eigen::Vector2d xy = xy_[i - 1] + f * (xy_[i] - xy_[i - 1]);
    const Eigen::Vector2d left(-tangent.y(), tangent.x());
    const double z = z_[i - 1] + std::clamp(f, 0.0, 1.0) * (z_[i] - z_[i - 1]);
    AgentPose p;
    const Eigen::Vector2d c = xy + a.lateral_m * left;
    p.centre = Eigen::Vector3d(c.x(), c.y(), z + a.clearance_m + a.half.z());
    p.yaw = std::atan2(tangent.y(), tangent.x());
    return p;
  }

  /// Whether world point w lies inside agent a's box (padded by pad_m) at time t.
  bool inside(const Agent& a, StampNs t_ns, const Eigen::Vector3d& w, double pad_m) const {
    const AgentPose p = pose(a, t_ns);
    const Eigen::Vector3d q = Eigen::AngleAxisd(-p.yaw, Eigen::Vector3d::UnitZ()) * (w - p.centre);
    return (q.cwiseAbs().array() <= a.half.array() + pad_m).all();
  }

  /// Ray-casts the agents into sweep `scan` (LiDAR frame, points at their own firing times);
  /// returns the number of points that became agent returns.
  std::size_t apply(LidarScan& scan) const {
    const Eigen::Isometry3d& T_imu_lidar = sim_.config().T_imu_lidar;
    const StampNs t_mid = scan.start_ns + (scan.end_ns - scan.start_ns) / 2;
    const Eigen::Vector3d p_mid = sim_.trajectory().evaluate(t_mid).p_world;
    // Only agents that can be within 120 m during the sweep; their poses at its ends (linear
    // in between: an agent moves at most 1.5 m in a sweep, along a path of 1 m segments).
    struct Near {
      const Agent* a;
      AgentPose p0, p1;
    };
    std::vector<Near> near;
    for (const Agent& a : agents_) {
      const AgentPose pm = pose(a, t_mid);
      if ((pm.centre - p_mid).norm() > 120.0) continue;
      near.push_back({&a, pose(a, scan.start_ns), pose(a, scan.end_ns)});
    }
    if (near.empty()) return 0;
    const double span_ns = std::max<double>(1.0, static_cast<double>(scan.end_ns - scan.start_ns));
    std::size_t changed = 0;
    for (LidarPoint& lp : scan.points) {
      const Eigen::Vector3d p_l(lp.x, lp.y, lp.z);
      const double range = p_l.norm();
      if (!(range > 0.0)) continue;
      const StampNs t = scan.start_ns + static_cast<StampNs>(lp.offset_ns);
      const sim::KinematicState ks = sim_.trajectory().evaluate(t);
      const Eigen::Isometry3d T_world_lidar =
          Eigen::Translation3d(ks.p_world) * ks.q_world_body * T_imu_lidar;
      const Eigen::Vector3d o = T_world_lidar.translation();
      const Eigen::Vector3d d = T_world_lidar.linear() * (p_l / range);
      const double f = static_cast<double>(lp.offset_ns) / span_ns;
      double best = range;
      for (const Near& n : near) {
        const Eigen::Vector3d c = n.p0.centre + f * (n.p1.centre - n.p0.centre);
        const double yaw =
            n.p0.yaw + f * std::remainder(n.p1.yaw - n.p0.yaw, 2.0 * 3.14159265358979323846);
        const Eigen::Matrix3d Rt =
            Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        const Eigen::Vector3d oo = Rt * (o - c);
        const Eigen::Vector3d dd = Rt * d;
        double t0 = 0.0;
        double t1 = best;
        for (int k = 0; k < 3 && t0 <= t1; ++k) {
          const double inv = 1.0 / dd[k];
          double ta = (-n.a->half[k] - oo[k]) * inv;
          double tb = (n.a->half[k] - oo[k]) * inv;
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        if (t0 <= t1 && t0 > 0.0 && t0 < best) best = t0;
      }
      if (best < range) {
        const Eigen::Vector3d q = p_l * (best / range);
        lp.x = static_cast<float>(q.x());
        lp.y = static_cast<float>(q.y());
        lp.z = static_cast<float>(q.z());
        ++changed;
      }
    }
    return changed;
  }

 private:
  const sim::Simulation& sim_;
  StampNs start_ns_ = 0;
  std::vector<double> s_;
  std::vector<Eigen::Vector2d> xy_;
  std::vector<double> z_;
  std::vector<Agent> agents_;
};

}  // namespace liod::test_support
