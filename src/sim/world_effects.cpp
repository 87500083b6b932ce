/// @file world_effects.cpp
/// The optional effects of a generated world: moving agents, bushes and grass, rough ground and
/// facade relief. Everything here draws from Builder::effects_rng, never from the static layout's
/// stream.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "scene_builder.hpp"

namespace liod::sim::detail {
namespace {

/// Agents keep at least this far (horizontally) from the whole sensor path at all times [m].
constexpr double kAgentPathGap_m = 1.0;
/// Agents' poses are checked against the path this often [s].
constexpr double kAgentCheckStep_s = 0.1;
/// Cars in one lane share the lane's speed and keep at least this far apart [m].
constexpr double kLaneSpacing_m = 12.0;
constexpr int kPlacementAttempts = 40;

/// Where agents move, per scene kind (lateral offsets left of the path, metres).
struct AgentLayout {
  struct Lane {
    double lateral = 0.0;
    double direction = 1.0;
    double speed_lo = 5.0;
    double speed_hi = 15.0;
  };
  std::vector<Lane> lanes;
  double kerb_lateral = 0.0;      ///< parked cars (0: none)
  double sidewalk_lateral = 0.0;  ///< pedestrians (0: none)
  double parked_share = 0.0;
  double pedestrian_share = 0.0;
};

AgentLayout layout_for(SceneKind kind, double clearance_m) {
  AgentLayout l;
  const double shift = std::max(0.0, clearance_m - 2.0);  // as generate_street moves its layout
  switch (kind) {
    case SceneKind::kStreet:
    case SceneKind::kField: {
      const double lane = std::max(1.95, 1.1 + shift);
      l.lanes = {{lane, -1.0, 5.0, 15.0}, {-lane, 1.0, 5.0, 15.0}};
      if (kind == SceneKind::kStreet) {
        l.kerb_lateral = 3.1 + shift;
        l.sidewalk_lateral = 5.2 + shift;
        l.parked_share = 0.15;
      } else {
        l.sidewalk_lateral = std::max(4.0, clearance_m + 1.0);
      }
      l.pedestrian_share = 0.25;
      break;
    }
    case SceneKind::kHighway:
      l.lanes = {{3.6, 1.0, 25.0, 33.0}, {8.4, -1.0, 22.0, 33.0}, {12.0, -1.0, 22.0, 33.0}};
      break;
    case SceneKind::kTunnel:
      l.lanes = {{3.6, -1.0, 12.0, 22.0}};
      break;
    case SceneKind::kRoom:
    case SceneKind::kCorridor:
      break;
  }
  return l;
}

/// The sensor's arc length on the guide at time t, from the timed path (guide arc = path start
/// + horizontal distance travelled).
class EgoArc {
 public:
  EgoArc(std::span<const Eigen::Vector3d> path, std::span<const StampNs> times, double s_start)
      : times_(times.begin(), times.end()) {
    double s = s_start;
    for (std::size_t i = 0; i < path.size(); ++i) {
      if (i > 0) s += (path[i] - path[i - 1]).head<2>().norm();
      arcs_.push_back(s);
    }
    if (times_.size() != arcs_.size()) times_.clear();
  }
  double at(StampNs t) const {
    if (times_.empty()) return arcs_.empty() ? 0.0 : arcs_.front();
    const auto it = std::lower_bound(times_.begin(), times_.end(), t);
    if (it == times_.end()) return arcs_.back();
    return arcs_[static_cast<std::size_t>(it - times_.begin())];
  }

 private:
  std::vector<StampNs> times_;
  std::vector<double> arcs_;
};

Shape2 agent_footprint(const Agent& a, const Eigen::Isometry3d& T) {
  const Eigen::Vector2d c = T.translation().head<2>();
  if (a.cylinder) return Shape2::disc(c, a.half_extents.x());
  const Eigen::Vector2d u = T.linear().col(0).head<2>().normalized();
  return {c, u, a.half_extents.x(), a.half_extents.y(), false};
}

/// True when the agent keeps kAgentPathGap_m from the path whenever it is active in [t0, t1].
bool agent_clear(const Builder& b, const Agent& a, StampNs t0, StampNs t1) {
  const StampNs step = from_seconds(kAgentCheckStep_s);
  for (StampNs t = t0; t <= t1 + step; t += step) {
    const Agent::State s = a.state(std::min(t, t1));
    if (s.active && !b.clear_of_path(agent_footprint(a, s.T_world_agent), kAgentPathGap_m)) {
      return false;
    }
  }
  return true;
}

void add_agents(Builder& b, SceneKind kind,
                const std::shared_ptr<const std::vector<LanePoint>>& guide, double path_start_s_m,
                std::span<const Eigen::Vector3d> path, std::span<const StampNs> times) {
  const WorldConfig& w = b.world;
  const AgentLayout layout = layout_for(kind, b.clearance_m());
  if (w.agents <= 0 || !guide || guide->size() < 10 || layout.lanes.empty()) return;
  Random& rng = b.effects_rng;
  const EgoArc ego(path, times, path_start_s_m);
  const StampNs t0 = w.start_ns;
  const StampNs t1 = std::max(w.end_ns, w.start_ns);
  const double span_s = to_seconds(t1 - t0);
  const double guide_len = static_cast<double>(guide->size() - 1);
  std::vector<double> lane_speed;
  for (const AgentLayout::Lane& lane : layout.lanes) {
    lane_speed.push_back(rng.uniform(lane.speed_lo, lane.speed_hi));
  }
  // Per lane, the arc positions of its cars at t0 (they share the speed, so gaps stay).
  std::vector<std::vector<double>> lane_positions(layout.lanes.size());
  const int n_parked =
      layout.kerb_lateral > 0.0 ? static_cast<int>(std::lround(w.agents * layout.parked_share)) : 0;
  const int n_ped = layout.sidewalk_lateral > 0.0
                        ? static_cast<int>(std::lround(w.agents * layout.pedestrian_share))
                        : 0;
  for (int i = 0; i < w.agents; ++i) {
    const AgentKind agent_kind = i < n_parked           ? AgentKind::kParkedCar
                                 : i < n_parked + n_ped ? AgentKind::kPedestrian
                                                        : AgentKind::kCar;
    for (int attempt = 0; attempt < kPlacementAttempts; ++attempt) {
      Agent a;
      a.id = static_cast<std::uint32_t>(b.effects.agents.size());
      a.kind = agent_kind;
      a.guide = guide;
      const StampNs t_ref = t0 + from_seconds(rng.uniform(0.0, span_s));
      const double s_ego = ego.at(t_ref);
      std::size_t lane_index = 0;
      if (agent_kind == AgentKind::kPedestrian) {
        a.cylinder = true;
        a.half_extents = {rng.uniform(0.22, 0.3), rng.uniform(0.22, 0.3),
                          0.5 * rng.uniform(1.55, 1.9)};
        a.half_extents.y() = a.half_extents.x();
        a.speed_mps = rng.uniform(0.8, 1.6);
        a.direction = rng.sign();
        a.lateral_m = rng.sign() * (layout.sidewalk_lateral + rng.uniform(-0.3, 0.3));
        a.s0_m = s_ego + rng.uniform(-80.0, 80.0);
        a.reflectivity = rng.uniform_f(0.15, 0.6);
      } else {
        lane_index =
            static_cast<std::size_t>(rng.integer(0, static_cast<int>(layout.lanes.size()) - 1));
        const AgentLayout::Lane& lane = layout.lanes[lane_index];
        a.half_extents = {rng.uniform(2.1, 2.45), rng.uniform(0.85, 0.95),
                          0.5 * rng.uniform(1.3, 1.7)};
        a.speed_mps = lane_speed[lane_index];
        a.direction = lane.direction;
        a.lateral_m = lane.lateral;
        a.reflectivity = rng.uniform_f(0.15, 0.8);
        if (agent_kind == AgentKind::kParkedCar) {
          // Parked at the kerb on the lane's side, a little ahead of where the sensor is when it
          // pulls out (so the pull-out is seen).
          a.parked_lateral_m = std::copysign(layout.kerb_lateral, lane.lateral);
          a.s0_m = s_ego + rng.uniform(15.0, 60.0);
        } else {
          a.s0_m = s_ego + rng.uniform(-60.0, 60.0);
        }
      }
      a.t_ref_ns = t_ref;
      if (a.s0_m < 5.0 || a.s0_m > guide_len - 5.0) continue;
      double sigma = 0.0;  // lane cars: arc position at t0
      if (agent_kind == AgentKind::kCar) {
        sigma = a.s0_m - a.direction * a.speed_mps * to_seconds(t_ref - t0);
        const auto& taken = lane_positions[lane_index];
        if (std::any_of(taken.begin(), taken.end(),
                        [&](double o) { return std::abs(o - sigma) < kLaneSpacing_m; })) {
          continue;
        }
      }
      Shape2 parked_spot;
      if (agent_kind == AgentKind::kParkedCar) {
        parked_spot = agent_footprint(a, a.state(t0).T_world_agent);
        if (!b.free(parked_spot, 0.3)) continue;
      }
      if (!agent_clear(b, a, t0, t1)) continue;
      if (agent_kind == AgentKind::kCar) lane_positions[lane_index].push_back(sigma);
      if (agent_kind == AgentKind::kParkedCar) b.occupy(parked_spot);
      b.effects.agents.push_back(std::move(a));
      break;
    }
  }
}

/// Bushes and grass patches beside the path, `lateral_min` or more from it, on the given sides.
void add_vegetation(Builder& b, const std::vector<LanePoint>& guide, double lateral_min,
                    double lateral_span, std::initializer_list<double> sides, double spacing_m) {
  const double density = std::clamp(b.world.foliage, 0.0, 1.0);
  if (density <= 0.0 || guide.size() < 2) return;
  Random& rng = b.effects_rng;
  const double len = static_cast<double>(guide.size() - 1);
  const auto attempts = static_cast<int>(density * len / spacing_m);
  for (const double side : sides) {
    for (int k = 0; k < attempts; ++k) {
      const LanePoint& g =
          guide[static_cast<std::size_t>(std::min(len, std::floor(rng.uniform(0.0, len))))];
      const Eigen::Vector2d left(-g.tangent.y(), g.tangent.x());
      const double yaw = std::atan2(g.tangent.y(), g.tangent.x());
      Object o;
      if (rng.chance(0.4)) {
        const double r = rng.uniform(0.4, 1.2);
        const Eigen::Vector2d xy =
            g.xy + side * (lateral_min + r + rng.uniform(0.0, lateral_span)) * left;
        o.foliage = {FoliageKind::kBush, kBushExtinction_per_m, rng.uniform_f(0.3, 0.5)};
        o.foliage_cylinders.push_back(
            make_post(xy, g.ground_z - 0.05, rng.uniform(0.6, 1.6), r, o.foliage.reflectivity));
      } else {
        const double hu = rng.uniform(1.0, 4.0);
        const double hv = rng.uniform(0.5, 2.0);
        const Eigen::Vector2d xy =
            g.xy + side * (lateral_min + hv + rng.uniform(0.0, lateral_span)) * left;
        o.foliage = {FoliageKind::kGrass, kGrassExtinction_per_m, rng.uniform_f(0.2, 0.4)};
        o.foliage_boxes.push_back(
            make_box(xy, g.ground_z - 0.05, g.ground_z + rng.uniform(0.15, 0.4),
                     yaw + rng.uniform(-0.2, 0.2), hu, hv, o.foliage.reflectivity));
      }
      b.commit(o, true, 0.2);
    }
  }
}

void add_rough_ground(Builder& b) {
  RoughGround& g = b.effects.rough_ground;
  g.amplitude_m = std::max(0.0, b.world.rough_ground_m);
  if (g.amplitude_m <= 0.0) {
    g.ground_ids.clear();
    return;
  }
  Random& rng = b.effects_rng;
  constexpr int kTerms = 6;
  double total = 0.0;
  for (int k = 0; k < kTerms; ++k) {
    // Wavelengths from 0.4 m (pebbles, ruts) to 5 m (bumps).
    const double wavelength = 0.4 * std::pow(12.5, static_cast<double>(k) / (kTerms - 1));
    const double dir = rng.uniform(0.0, 2.0 * std::numbers::pi);
    RoughGround::Term t;
    t.k = 2.0 * std::numbers::pi / wavelength * Eigen::Vector2d(std::cos(dir), std::sin(dir));
    t.weight = rng.uniform(0.5, 1.0) * std::sqrt(wavelength);  // longer waves carry more
    t.phase = rng.uniform(0.0, 2.0 * std::numbers::pi);
    total += t.weight;
    g.terms.push_back(t);
  }
  g.lipschitz = 0.0;
  for (RoughGround::Term& t : g.terms) {
    t.weight /= total;
    g.lipschitz += g.amplitude_m * t.weight * t.k.norm();
  }
}

}  // namespace

void add_facade_relief(Builder& b, const GuideSample& g, double side, double offset, double length,
                       double height, float reflectivity) {
  Random& rng = b.effects_rng;
  const double floor_h = rng.uniform(3.0, 3.6);
  const auto floors = static_cast<int>(std::floor(height / floor_h));
  constexpr double kProud_m = 0.15;  // bands and piers stand this far proud: window recesses
  const double z0 = g.ground_z;
  const double yaw = g.yaw();
  const auto at = [&](double along, double depth) {
    return g.offset(along, side * (offset - depth));
  };
  Object relief;
  // Floor bands (spandrels) under each upper floor's windows.
  for (int f = 1; f < floors; ++f) {
    const double z = z0 + f * floor_h;
    relief.boxes.push_back(make_box(at(0.0, 0.5 * kProud_m), z - 0.15, z + 0.85, yaw, 0.5 * length,
                                    0.5 * kProud_m, reflectivity));
  }
  // Piers between the window columns.
  const double bay = rng.uniform(2.5, 4.0);
  const auto bays = std::max(1, static_cast<int>(std::floor(length / bay)));
  const double bay_len = length / bays;
  for (int k = 0; k <= bays; ++k) {
    const double along = -0.5 * length + k * bay_len;
    relief.boxes.push_back(make_box(at(along, 0.5 * kProud_m), z0, z0 + height, yaw, 0.25,
                                    0.5 * kProud_m, reflectivity));
  }
  // Balconies: a slab and a railing in front of some bays of the upper floors.
  if (rng.chance(0.4)) {
    const double depth = rng.uniform(0.8, 1.2);
    for (int f = 1; f < floors; ++f) {
      for (int k = 0; k < bays; k += 2) {
        const double along = -0.5 * length + (k + 0.5) * bay_len;
        const double z = z0 + f * floor_h;
        const double half_w = 0.5 * bay_len - 0.3;
        relief.boxes.push_back(
            make_box(at(along, 0.5 * depth), z - 0.15, z, yaw, half_w, 0.5 * depth, reflectivity));
        relief.boxes.push_back(
            make_box(at(along, depth - 0.03), z, z + 1.0, yaw, half_w, 0.03, 0.5F * reflectivity));
      }
    }
  }
  // Ground-floor pillars (an arcade) in front of the facade.
  if (rng.chance(0.3)) {
    for (int k = 0; k <= bays; ++k) {
      const double along = -0.5 * length + k * bay_len;
      relief.cylinders.push_back(
          make_post(at(along, 0.5), z0 - 0.1, floor_h + 0.1, 0.2, reflectivity));
    }
  }
  b.commit(relief, false);
}

void add_world_effects(Builder& b, SceneKind kind,
                       const std::shared_ptr<const std::vector<LanePoint>>& guide,
                       double path_start_s_m, std::span<const Eigen::Vector3d> path,
                       std::span<const StampNs> path_times) {
  add_agents(b, kind, guide, path_start_s_m, path, path_times);
  if (guide) {
    const double shift = std::max(0.0, b.clearance_m() - 2.0);
    switch (kind) {
      case SceneKind::kStreet:
        add_vegetation(b, *guide, 6.0 + shift, 8.0, {1.0, -1.0}, 3.0);
        break;
      case SceneKind::kField:
        add_vegetation(b, *guide, b.clearance_m() + 1.0, 40.0, {1.0, -1.0}, 4.0);
        break;
      case SceneKind::kHighway:
        add_vegetation(b, *guide, 6.0, 30.0, {-1.0}, 8.0);
        add_vegetation(b, *guide, 16.0, 30.0, {1.0}, 8.0);
        break;
      default:
        break;
    }
  }
  add_rough_ground(b);
}

}  // namespace liod::sim::detail
