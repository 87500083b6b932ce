// The messy world: moving agents (motion, safety, exact intersection, labelled points), foliage
// (random depth per ray), rough ground (a repeatable surface), the tunnel's sparse features, and
// the default world unchanged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "liod/sim/simulation.hpp"
#include "liod/sim/world.hpp"

namespace liod::sim {
namespace {

SimulationConfig street_config(int agents, double foliage, double rough_m) {
  SimulationConfig c;
  c.seed = 21;
  c.scene = SceneKind::kStreet;
  c.motion.kind = MotionKind::kDrive;
  c.motion.seed = c.seed;
  c.motion.duration_s = 12.0;
  c.rest_s = 1.0;
  c.lidar = "VLP-16";
  c.noise.range_sigma_m = 0.0;
  c.noise.dropout_probability = 0.0;
  c.world.agents = agents;
  c.world.foliage = foliage;
  c.world.rough_ground_m = rough_m;
  return c;
}

Simulation make(const SimulationConfig& c) {
  auto s = Simulation::create(c);
  EXPECT_TRUE(s) << s.error();
  return std::move(*s);
}

Eigen::Isometry3d world_lidar(const Simulation& sim, StampNs t) {
  const KinematicState s = sim.trajectory().evaluate(t);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = s.q_world_body.toRotationMatrix();
  T.translation() = s.p_world;
  return T * sim.config().T_imu_lidar;
}

/// Independent reference: signed distance from p to an oriented box (negative inside).
double box_distance(const Box& b, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = (b.T_world_box.inverse() * p).cwiseAbs() - b.half_extents;
  const double outside = q.cwiseMax(0.0).norm();
  return outside + std::min(q.maxCoeff(), 0.0);
}

double cylinder_distance(const Cylinder& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = p - c.base_center;
  const double radial = std::hypot(d.x(), d.y()) - c.radius;
  const double axial = std::abs(d.z() - 0.5 * c.height) - 0.5 * c.height;
  return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0)) +
         std::min(std::max(radial, axial), 0.0);
}

double agent_distance(const Agent& a, StampNs t, const Eigen::Vector3d& p) {
  const Agent::State s = a.state(t);
  if (!s.active) return 1e9;
  return a.cylinder ? cylinder_distance(a.cylinder_at(s.T_world_agent), p)
                    : box_distance(a.box_at(s.T_world_agent), p);
}

TEST(WorldAgents, MoveAsSpecifiedAndKeepClearOfThePath) {
  const Simulation sim = make(street_config(30, 0.0, 0.0));
  const auto& agents = sim.effects().agents;
  ASSERT_EQ(agents.size(), 30U);
  std::map<AgentKind, int> kinds;
  const StampNs t0 = sim.trajectory().start_ns();
  const StampNs t1 = sim.trajectory().end_ns();
  for (const Agent& a : agents) {
    ++kinds[a.kind];
    if (a.kind == AgentKind::kPedestrian) {
      EXPECT_GE(a.speed_mps, 0.8);
      EXPECT_LE(a.speed_mps, 1.6);
    } else {
      EXPECT_GE(a.speed_mps, 5.0);
      EXPECT_LE(a.speed_mps, 15.0);
    }
    // Speed over 0.5 s windows where the agent is active and cruising (not pulling out).
    const StampNs from = a.kind == AgentKind::kParkedCar ? a.t_ref_ns + 10 * kNsPerSecond : t0;
    for (StampNs t = from; t + kNsPerSecond / 2 <= t1; t += kNsPerSecond) {
      const Agent::State s0 = a.state(t);
      const Agent::State s1 = a.state(t + kNsPerSecond / 2);
      if (!s0.active || !s1.active) continue;
      const double v =
          (s1.T_world_agent.translation() - s0.T_world_agent.translation()).norm() / 0.5;
      // The lane is offset from the guide: in curves the agent runs up to ~35 % slower/faster.
      EXPECT_NEAR(v, a.speed_mps, 0.35 * a.speed_mps) << "agent " << a.id;
      // Heading along the motion.
      const Eigen::Vector3d dir =
          (s1.T_world_agent.translation() - s0.T_world_agent.translation()).normalized();
      EXPECT_GT(dir.dot(s0.T_world_agent.linear().col(0)), 0.9) << "agent " << a.id;
    }
    if (a.kind == AgentKind::kParkedCar) {
      const Agent::State before = a.state(a.t_ref_ns - kNsPerSecond);
      const Agent::State at = a.state(a.t_ref_ns);
      EXPECT_LT((before.T_world_agent.translation() - at.T_world_agent.translation()).norm(), 1e-9);
      EXPECT_NEAR(before.lateral_m, a.parked_lateral_m, 1e-12);
    }
    // Never within 1 m (horizontally) of where the sensor is at that time.
    for (StampNs t = t0; t <= t1; t += kNsPerSecond / 20) {
      const Agent::State s = a.state(t);
      if (!s.active) continue;
      Eigen::Vector3d p = sim.trajectory().evaluate(t).p_world;
      p.z() = s.T_world_agent.translation().z();
      ASSERT_GT(agent_distance(a, t, p), 0.99) << "agent " << a.id;
    }
  }
  EXPECT_EQ(kinds[AgentKind::kParkedCar], 5);   // 15 % of 30, rounded
  EXPECT_EQ(kinds[AgentKind::kPedestrian], 8);  // 25 %
  EXPECT_EQ(kinds[AgentKind::kCar], 17);
}

TEST(WorldAgents, IntersectionMatchesABruteForceReference) {
  const Simulation sim = make(street_config(25, 0.0, 0.0));
  const WorldEffects& fx = sim.effects();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const StampNs t0 = sim.trajectory().start_ns();
  const double span = to_seconds(sim.trajectory().end_ns() - t0);
  int hits = 0;
  for (int i = 0; i < 4000; ++i) {
    const StampNs t = t0 + from_seconds(span * 0.5 * (u(rng) + 1.0));
    // Rays from near the sensor towards random nearby agents or random directions.
    const Eigen::Vector3d o = sim.trajectory().evaluate(t).p_world;
    Eigen::Vector3d d(u(rng), u(rng), 0.3 * u(rng));
    if (i % 2 == 0) {
      const Agent& a = fx.agents[static_cast<std::size_t>(i / 2) % fx.agents.size()];
      const Agent::State s = a.state(t);
      if (s.active)
        d = s.T_world_agent.translation() + 0.8 * Eigen::Vector3d(u(rng), u(rng), u(rng)) - o;
    }
    const Ray ray{o, d.normalized()};
    Hit got;
    std::size_t which = 0;
    const bool found = fx.intersect_agents(ray, t, 1e-6, 200.0, got, &which);
    // Reference: a scene of the agents' primitives at time t, tested brute force.
    Scene ref;
    std::vector<std::uint32_t> ids;
    for (const Agent& a : fx.agents) {
      const Agent::State s = a.state(t);
      if (!s.active) continue;
      if (a.cylinder) {
        ref.add(a.cylinder_at(s.T_world_agent));
      } else {
        ref.add(a.box_at(s.T_world_agent));
      }
      ids.push_back(a.id);
    }
    Hit want;
    const bool expected = ref.intersect_brute_force(ray, 1e-6, 200.0, want);
    ASSERT_EQ(found, expected) << "ray " << i;
    if (!found) continue;
    ++hits;
    EXPECT_NEAR(got.distance, want.distance, 1e-9);
    EXPECT_EQ(fx.agents[which].id, ids[want.primitive_id]);
    EXPECT_NEAR(agent_distance(fx.agents[which], t, ray.origin + got.distance * ray.direction), 0.0,
                1e-7);
  }
  EXPECT_GT(hits, 500);
}

TEST(WorldAgents, LabelledPointsLieOnAgentsAndNotOnTheStaticScene) {
  const Simulation sim = make(street_config(40, 0.0, 0.0));
  const ScanSimulator& lidar = sim.lidar();
  ASSERT_NE(lidar.effects(), nullptr);
  const double res = sim.lidar_model().range_resolution_m;
  std::size_t agent_points = 0;
  std::size_t static_points = 0;
  std::size_t agent_at_static = 0;  // an agent touching a static surface (a pole, a trunk)
  for (std::size_t k = 10; k < lidar.num_sweeps(); k += 15) {
    std::vector<std::uint8_t> labels;
    SweepStats st;
    const LidarScan scan = lidar.sweep(k, &st, nullptr, &labels);
    ASSERT_EQ(labels.size(), scan.points.size());
    EXPECT_EQ(st.agent_returns,
              static_cast<std::size_t>(std::count(labels.begin(), labels.end(), 1)));
    for (std::size_t i = 0; i < scan.points.size(); i += 7) {
      const LidarPoint& p = scan.points[i];
      const StampNs t = scan.start_ns + p.offset_ns;
      const Eigen::Isometry3d T = world_lidar(sim, t);
      const Eigen::Vector3d p_w = T * Eigen::Vector3d(p.x, p.y, p.z);
      const Eigen::Vector3d o = T.translation();
      const double range = (p_w - o).norm();
      double nearest = 1e9;
      for (const Agent& a : sim.effects().agents)
        nearest = std::min(nearest, agent_distance(a, t, p_w));
      Hit h;
      const bool static_hit = sim.scene().intersect(Ray{o, (p_w - o).normalized()}, 1e-6, 1e3, h);
      if (labels[i] == static_cast<std::uint8_t>(PointLabel::kAgent)) {
        ++agent_points;
        ASSERT_LT(std::abs(nearest), res + 1e-4) << "sweep " << k << " point " << i;
        // The static scene alone puts the surface farther away (or nowhere).
        if (static_hit && h.distance <= range + 0.01) ++agent_at_static;
      } else {
        ++static_points;
        ASSERT_EQ(labels[i], static_cast<std::uint8_t>(PointLabel::kStatic));
        ASSERT_TRUE(static_hit);
        EXPECT_NEAR(h.distance, range, res + 1e-4) << "sweep " << k << " point " << i;
      }
    }
  }
  EXPECT_GT(agent_points, 200U);
  EXPECT_GT(static_points, 2000U);
  EXPECT_LT(static_cast<double>(agent_at_static), 0.01 * static_cast<double>(agent_points));
}

/// Per (column, beam) range of a sweep at rest, by label.
std::map<std::pair<std::uint64_t, std::uint32_t>, std::pair<double, std::uint8_t>> ranges(
    const ScanSimulator& lidar, std::size_t k) {
  std::vector<RayReturn> returns;
  std::vector<std::uint8_t> labels;
  lidar.sweep(k, nullptr, &returns, &labels);
  std::map<std::pair<std::uint64_t, std::uint32_t>, std::pair<double, std::uint8_t>> out;
  // An Ouster fires a fixed number of columns per sweep at fixed head angles.
  const auto per_sweep = static_cast<std::uint64_t>(lidar.config().model.groups_per_sweep);
  for (std::size_t i = 0; i < returns.size(); ++i) {
    out[{returns[i].group % per_sweep, returns[i].beam}] = {returns[i].range_m, labels[i]};
  }
  return out;
}

TEST(WorldClutter, FoliageReturnsVaryBetweenPassesRoughGroundDoesNot) {
  SimulationConfig c = street_config(0, 1.0, 0.08);
  c.rest_s = 2.0;
  c.lidar = "OS1-64";
  c.lidar_mode = "512x10";
  const Simulation sim = make(c);
  ASSERT_FALSE(sim.effects().foliage_volumes.empty());
  // Sweeps 2 and 12 are both inside the rest period: the same rays from the same pose.
  const auto a = ranges(sim.lidar(), 2);
  const auto b = ranges(sim.lidar(), 12);
  std::size_t foliage_pairs = 0;
  std::size_t foliage_moved = 0;
  std::size_t static_pairs = 0;
  std::size_t static_moved = 0;
  for (const auto& [key, ra] : a) {
    const auto it = b.find(key);
    if (it == b.end()) continue;
    const auto& rb = it->second;
    if (ra.second == 2 && rb.second == 2) {
      ++foliage_pairs;
      if (std::abs(ra.first - rb.first) > 0.02) ++foliage_moved;
    } else if (ra.second == 0 && rb.second == 0) {
      ++static_pairs;
      if (std::abs(ra.first - rb.first) > 1e-9) ++static_moved;
    }
  }
  EXPECT_GT(foliage_pairs, 100U);
  EXPECT_GT(static_pairs, 5000U);
  EXPECT_GT(static_cast<double>(foliage_moved), 0.6 * static_cast<double>(foliage_pairs));
  EXPECT_EQ(static_moved, 0U) << "static and rough-ground returns are repeatable";
}

TEST(WorldClutter, RoughGroundPointsLieOnTheHeightField) {
  const Simulation sim = make(street_config(0, 0.0, 0.06));
  const RoughGround& g = sim.effects().rough_ground;
  ASSERT_TRUE(g.enabled());
  const double ground_z = sim.scene().rects()[0].center.z();
  const LidarScan scan = sim.lidar().sweep(30);
  std::size_t on_ground = 0;
  double max_h = 0.0;
  for (const LidarPoint& p : scan.points) {
    const Eigen::Vector3d p_w =
        world_lidar(sim, scan.start_ns + p.offset_ns) * Eigen::Vector3d(p.x, p.y, p.z);
    const double above = p_w.z() - ground_z;
    if (above > 0.2) continue;
    // Only points whose ray meets the flat ground (not a pole's or a trunk's foot).
    const Eigen::Vector3d o = world_lidar(sim, scan.start_ns + p.offset_ns).translation();
    Hit h;
    if (!sim.scene().intersect(Ray{o, (p_w - o).normalized()}, 1e-6, 1e3, h) ||
        !g.is_ground(h.primitive_id)) {
      continue;
    }
    ++on_ground;
    max_h = std::max(max_h, above);
    EXPECT_NEAR(above, g.height(p_w.head<2>()), 3e-3) << p_w.transpose();
    EXPECT_GE(above, -3e-3);
    EXPECT_LE(above, 2.0 * g.amplitude_m + 3e-3);
  }
  EXPECT_GT(on_ground, 3000U);
  EXPECT_GT(max_h, 0.5 * g.amplitude_m);  // really not flat
}

TEST(WorldScenes, TunnelHasItsFeaturesOnlyEvery40To80Metres) {
  SceneConfig sc;
  sc.kind = SceneKind::kTunnel;
  sc.seed = 4;
  sc.clearance_m = 3.0;
  std::vector<Eigen::Vector3d> path;
  for (int i = 0; i <= 1000; ++i) path.emplace_back(0.5 * i, 0.0, 0.0);  // 500 m
  const GeneratedWorld w = generate_world(sc, WorldConfig{}, path);
  ASSERT_GE(w.features.size(), 8U);
  for (std::size_t i = 1; i < w.features.size(); ++i) {
    const double gap = w.features[i].s_m - w.features[i - 1].s_m;
    EXPECT_GE(gap, 40.0);
    EXPECT_LE(gap, 80.0);
  }
  // Lateral and upward rays every metre: the cross-section is the same everywhere except within
  // 6 m of a feature.
  const auto cast = [&](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    Hit h;
    return w.scene.intersect(Ray{o, d}, 1e-6, 100.0, h) ? h.distance : -1.0;
  };
  const Eigen::Vector3d o0(0.0, 0.0, 0.0);
  const double left0 = cast(o0, Eigen::Vector3d::UnitY());
  const double right0 = cast(o0, -Eigen::Vector3d::UnitY());
  const double up0 = cast(o0, Eigen::Vector3d(0.0, 0.3, 1.0).normalized());
  EXPECT_NEAR(right0, 3.3, 1e-9);
  EXPECT_NEAR(left0, 5.85, 1e-9);
  int differing = 0;
  for (double x = 0.0; x <= 500.0; x += 1.0) {
    const Eigen::Vector3d o(x, 0.0, 0.0);
    const bool same = std::abs(cast(o, Eigen::Vector3d::UnitY()) - left0) < 1e-6 &&
                      std::abs(cast(o, -Eigen::Vector3d::UnitY()) - right0) < 1e-6 &&
                      std::abs(cast(o, Eigen::Vector3d(0.0, 0.3, 1.0).normalized()) - up0) < 1e-6;
    if (same) continue;
    ++differing;
    const double near = std::ranges::min(w.features, {}, [&](const SceneFeature& f) {
                          return std::abs(f.xy.x() - x);
                        }).xy.x();
    EXPECT_LE(std::abs(near - x), 6.0) << "a change of cross-section at x = " << x;
  }
  EXPECT_GT(differing, 3);
  EXPECT_LT(differing, 60);
  // The tunnel covers the whole path and beyond: nothing but the end walls far ahead.
  const double ahead = cast(Eigen::Vector3d(500.0, 0.0, 0.0), Eigen::Vector3d::UnitX());
  EXPECT_TRUE(ahead < 0.0 || ahead > 99.0) << ahead;
}

TEST(WorldScenes, FieldIsNearlyFeatureless) {
  SceneConfig sc;
  sc.kind = SceneKind::kField;
  sc.clearance_m = 3.0;
  std::vector<Eigen::Vector3d> path;
  for (int i = 0; i <= 2000; ++i) path.emplace_back(0.5 * i, 0.0, 0.0);  // 1 km
  const Scene s = generate_scene(sc, path);
  // Ground and at most a few dozen small objects over 1.2 km of guide.
  EXPECT_EQ(s.rects().size(), 1U);
  EXPECT_LT(s.size(), 80U);
}

TEST(WorldScenes, HighwayMotionCruisesAtTheGivenSpeed) {
  MotionConfig m;
  m.kind = MotionKind::kHighway;
  m.duration_s = 50.0;
  m.speed_mps = 28.0;
  const Trajectory t = make_motion(m);
  const KinematicState s = t.evaluate(t.start_ns() + from_seconds(40.0));
  EXPECT_NEAR(s.v_world.norm(), 28.0, 0.02);  // the body's pitch and vibration add a little
  EXPECT_GT(t.evaluate(t.end_ns()).p_world.norm(), 1000.0);
}

TEST(WorldDefaults, NoEffectsAndTheSameStaticLayoutWithThem) {
  const Simulation plain = make(street_config(0, 0.0, 0.0));
  EXPECT_TRUE(plain.effects().empty());
  EXPECT_EQ(plain.lidar().effects(), nullptr);
  // Agents and rough ground leave the static scene as it is.
  const Simulation fx = make(street_config(20, 0.0, 0.05));
  ASSERT_EQ(fx.scene().size(), plain.scene().size());
  for (std::size_t i = 0; i < plain.scene().boxes().size(); ++i) {
    EXPECT_TRUE(fx.scene().boxes()[i].T_world_box.isApprox(plain.scene().boxes()[i].T_world_box));
  }
  // Foliage turns the solid crowns into volumes: one static primitive fewer per volume canopy.
  const Simulation leafy = make(street_config(0, 0.5, 0.0));
  const auto canopies = static_cast<std::size_t>(
      std::count_if(leafy.effects().foliage_volumes.begin(), leafy.effects().foliage_volumes.end(),
                    [](const FoliageVolume& v) { return v.kind == FoliageKind::kCanopy; }));
  EXPECT_GT(canopies, 0U);
  EXPECT_EQ(leafy.scene().size() + canopies, plain.scene().size());
}

TEST(WorldDefaults, BadWorldValuesAreRejected) {
  SimulationConfig c = street_config(0, 0.0, 0.0);
  c.world.foliage = 1.5;
  EXPECT_FALSE(Simulation::create(c));
  c.world.foliage = 0.0;
  c.world.rough_ground_m = -0.1;
  EXPECT_FALSE(Simulation::create(c));
  c.world.rough_ground_m = 0.0;
  c.world.agents = -3;
  EXPECT_FALSE(Simulation::create(c));
}

}  // namespace
}  // namespace liod::sim
