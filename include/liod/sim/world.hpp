#pragma once
/// @file world.hpp
/// The messy parts of a simulated world, each off by default: moving agents (cars, parked cars
/// that pull out, pedestrians) whose poses are functions of time, volumetric foliage (canopies,
/// bushes, grass) that returns at a random depth per ray, and rough ground (a deterministic
/// height field over the flat ground). Ground truth of what they did: each returned point is
/// labelled (PointLabel) and the agents' trajectories are exact functions anyone can evaluate.
/// All members are const after generation and thread-safe to query.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "liod/sim/scene.hpp"
#include "liod/types/stamp.hpp"

namespace liod::sim {

/// What a returned point hit. Stored as one byte per point in DIR/labels/NNNNNN.bin.
enum class PointLabel : std::uint8_t {
  kStatic = 0,   ///< the static scene (rigid, repeatable surfaces, including rough ground)
  kAgent = 1,    ///< a moving agent (or a parked car that pulls out)
  kFoliage = 2,  ///< inside a foliage volume (random depth per ray)
};

/// One sample of a horizontal guide line (the sensor path resampled every metre, extended
/// beyond both ends): agents move along it at a lateral offset.
struct LanePoint {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d tangent = Eigen::Vector2d::UnitX();  ///< unit
  double ground_z = 0.0;                               ///< ground height under xy [m]
};

enum class AgentKind : std::uint8_t { kCar, kParkedCar, kPedestrian };
std::string_view agent_kind_name(AgentKind kind);

/// A rigid agent moving along a guide line. Its frame: origin at the centre of its primitive,
/// x along its heading, z up. Position at time t: guide point at arc length s(t) plus lateral(t)
/// to the left of it; heading: the guide's tangent there, turned by the lateral rate, reversed
/// when moving against the guide.
///  - car: s(t) = s0 + direction * speed * (t - t_ref), lateral constant;
///  - parked car: at rest at s0, parked_lateral until t_ref; then accelerates (quintic
///    smoothstep, peak 2 m/s^2) to speed along direction while moving to lateral within 4 s;
///  - pedestrian: as a car, at walking speed, on the sidewalk.
/// An agent is active while s(t) lies on the guide (more than 3 m from its ends); an inactive
/// agent is not in the world (it left the mapped streets).
struct Agent {
  std::uint32_t id = 0;
  AgentKind kind = AgentKind::kCar;
  std::shared_ptr<const std::vector<LanePoint>> guide;  ///< 1 m spacing
  double s0_m = 0.0;
  double speed_mps = 10.0;
  double direction = 1.0;  ///< +1 along the guide, -1 against it
  double lateral_m = 0.0;  ///< left of the guide while moving [m]
  double parked_lateral_m = 0.0;
  StampNs t_ref_ns = 0;
  bool cylinder = false;  ///< pedestrian: a vertical cylinder (radius = half_extents.x())
  Eigen::Vector3d half_extents = Eigen::Vector3d(2.2, 0.9, 0.75);  ///< [m]
  float reflectivity = 0.5F;

  struct State {
    bool active = false;
    Eigen::Isometry3d T_world_agent = Eigen::Isometry3d::Identity();
    double s_m = 0.0;
    double lateral_m = 0.0;
  };
  State state(StampNs t_ns) const;

  /// The agent's primitive at a pose (a box, or a cylinder standing on its base).
  Box box_at(const Eigen::Isometry3d& T_world_agent) const;
  Cylinder cylinder_at(const Eigen::Isometry3d& T_world_agent) const;
  /// Exact nearest hit of the agent's primitive at time t (false when inactive).
  bool intersect(const Ray& ray, StampNs t_ns, double t_min, double t_max, Hit& hit) const;
};

enum class FoliageKind : std::uint8_t { kCanopy, kBush, kGrass };

/// How a foliage volume scatters: a ray inside travels an exponentially distributed free path of
/// mean 1 / extinction before it returns (Beer-Lambert), or leaves the volume without a return.
struct FoliageVolume {
  FoliageKind kind = FoliageKind::kCanopy;
  double extinction_per_m = 2.0;
  float reflectivity = 0.5F;
};

/// A deterministic height field over the ground: h(x, y) = A (1 + sum_k a_k sin(k_k . xy +
/// phi_k)) with sum a_k = 1, so 0 <= h <= 2A, displaced along the ground's normal.
struct RoughGround {
  double amplitude_m = 0.0;
  struct Term {
    Eigen::Vector2d k = Eigen::Vector2d::Zero();  ///< wave vector [rad/m]
    double weight = 0.0;
    double phase = 0.0;
  };
  std::vector<Term> terms;
  double lipschitz = 0.0;  ///< bound of |grad h|
  /// Ground primitive ids of the static scene (sorted) the height field lies on.
  std::vector<std::uint32_t> ground_ids;

  double height(const Eigen::Vector2d& xy) const;
  Eigen::Vector2d gradient(const Eigen::Vector2d& xy) const;
  bool enabled() const { return amplitude_m > 0.0 && !terms.empty(); }
  bool is_ground(std::uint32_t primitive_id) const;
};

/// A sparse landmark of a scene that is otherwise uniform (tunnel niches, signs, lamps,
/// cross-passages), for tests and sim.json.
struct SceneFeature {
  double s_m = 0.0;  ///< arc length along the guide (0 = the path's start)
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  std::string_view kind;
};

/// Everything in a world beyond the static scene. Empty (no effect) by default.
struct WorldEffects {
  std::vector<Agent> agents;
  Scene foliage;                               ///< foliage volumes as primitives (built)
  std::vector<FoliageVolume> foliage_volumes;  ///< by primitive id of `foliage`
  RoughGround rough_ground;

  bool empty() const {
    return agents.empty() && foliage_volumes.empty() && !rough_ground.enabled();
  }
  /// Nearest agent hit at time t over all agents (brute force); agent index in *which.
  bool intersect_agents(const Ray& ray, StampNs t_ns, double t_min, double t_max, Hit& hit,
                        std::size_t* which = nullptr) const;
  /// Entry and exit distances of the ray in foliage primitive `id` after t_min.
  bool foliage_span(std::uint32_t id, const Ray& ray, double t_min, double& t_in,
                    double& t_out) const;
  /// Moves a ground hit at distance t (of the flat ground, normal n facing the ray) onto the
  /// rough surface; returns the new distance (<= t) and sets the new normal.
  double rough_ground_hit(const Ray& ray, double t, Eigen::Vector3d& normal) const;
};

/// Which effects to build, all off by default.
struct WorldConfig {
  /// Moving agents. Street/field: 60 % cars driving in both directions (5-15 m/s) in the lanes
  /// beside the path, 15 % parked cars that pull out, 25 % pedestrians on the sidewalks;
  /// highway/tunnel: cars only (highway 22-33 m/s, tunnel 12-22 m/s). Room/corridor: none.
  int agents = 0;
  /// Foliage density in [0, 1]: tree canopies become volumes and bushes and grass patches are
  /// added, their number proportional to the density. 0: none.
  double foliage = 0.0;
  double rough_ground_m = 0.0;  ///< height-field amplitude over the ground [m], 0 = flat
  bool facade_relief = false;   ///< street buildings get floor bands, piers, balconies, pillars
  /// The time span the agents' motions are laid out for [ns].
  StampNs start_ns = 0;
  StampNs end_ns = 0;
};

/// A generated world: the static scene, the effects and the scene's sparse features.
struct GeneratedWorld {
  Scene scene;
  WorldEffects effects;
  std::vector<SceneFeature> features;
  /// The guide line agents move along (the path resampled every metre, extended both ways), and
  /// the arc length on it where the path starts [m].
  std::shared_ptr<const std::vector<LanePoint>> guide;
  double path_start_s_m = 0.0;
};

/// generate_scene() plus the effects of `world`. The static scene does not depend on the
/// effects except where they replace parts of it (foliage: solid tree crowns become volumes;
/// facade relief adds to the facades), and each effect draws from its own seeded stream, so the
/// same seed gives the same static layout with and without them. `path_times` (optional, one
/// per path point, same order) lets agents be placed where the sensor passes at their time.
GeneratedWorld generate_world(const SceneConfig& config, const WorldConfig& world,
                              std::span<const Eigen::Vector3d> path_world,
                              std::span<const StampNs> path_times = {});

}  // namespace liod::sim
