#pragma once
/// @file scene.hpp
/// Procedural, seeded 3-D scenes built from rectangles (bounded planes), oriented boxes and capped
/// cylinders, with exact ray casting accelerated by a bounding-volume hierarchy.
/// All coordinates are in the world frame (z up, metres). A built Scene is immutable, and
/// intersect() is thread-safe.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace liod::sim {

/// What a surface looks like to a LiDAR.
struct Material {
  float reflectivity = 0.5F;  ///< Lambertian reflectivity in [0, 1]
};

/// A bounded planar rectangle: centre + two orthonormal in-plane axes and half extents.
/// Use a very large half extent (e.g. 1e5 m) for ground planes.
struct Rect {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX();  ///< unit, in-plane
  Eigen::Vector3d axis_v = Eigen::Vector3d::UnitY();  ///< unit, in-plane, orthogonal to axis_u
  double half_u = 1.0;                                ///< [m]
  double half_v = 1.0;                                ///< [m]
  Material material;
};

/// An oriented box: pose of the box frame in the world and half extents along its axes.
struct Box {
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Ones();  ///< [m]
  Material material;
};

/// A capped cylinder: centre of its bottom disc, unit axis, radius and height.
struct Cylinder {
  Eigen::Vector3d base_center = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit
  double radius = 0.1;                              ///< [m]
  double height = 1.0;                              ///< [m]
  Material material;
};

struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  ///< unit
};

struct Hit {
  double distance = 0.0;                              ///< along the ray [m]
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit surface normal facing the ray origin
  float reflectivity = 0.0F;
  std::uint32_t primitive_id = 0;  ///< index in add order over all primitive kinds
};

/// Axis-aligned bounding box.
struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-1e300);
};

/// A set of primitives with exact nearest-hit ray casting.
///
/// Very large primitives (ground planes, long walls) are kept out of the hierarchy and tested for
/// every ray; all others sit in a bounding-volume hierarchy built with the binned surface-area
/// heuristic (Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", IEEE RT 2007),
/// traversed front to back with early termination at the current nearest hit.
///
/// Thread-safety: add()/build() must not run concurrently with anything else; the const members
/// may be called from any number of threads at once.
class Scene {
 public:
  /// Each add returns the primitive id (index in add order over all primitive kinds). Adding
  /// after build() invalidates the hierarchy until the next build(). Inputs are sanitised: axes are
  /// re-normalised (a Rect's axis_v is made orthogonal to axis_u, a zero axis becomes a world
  /// axis) and negative extents are replaced by their absolute values.
  std::uint32_t add(const Rect& r);
  std::uint32_t add(const Box& b);
  std::uint32_t add(const Cylinder& c);

  /// Builds the bounding-volume hierarchy. Must be called before intersect() for speed; without
  /// it intersect() falls back to testing every primitive (same result, slow).
  void build();

  /// Nearest intersection with distance in (t_min, t_max). Exact for every primitive kind. Of two
  /// hits at exactly the same distance the lower primitive id wins. The ray direction must be unit
  /// for Hit::distance to be in metres. Non-finite rays never hit.
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const;

  /// Reference for intersect(): tests every primitive, ignores the hierarchy. Same result.
  bool intersect_brute_force(const Ray& ray, double t_min, double t_max, Hit& hit) const;

  /// Exact test of primitive `id` alone (false for an unknown id). From inside a box or a
  /// cylinder the hit is where the ray leaves it.
  bool intersect_one(std::uint32_t id, const Ray& ray, double t_min, double t_max, Hit& hit) const;

  std::size_t size() const;
  /// Union of the bounds of all primitives (default, empty Aabb when there are none).
  Aabb bounds() const;

  /// The stored (sanitised) primitives of each kind, in add order within that kind.
  std::span<const Rect> rects() const { return rects_; }
  std::span<const Box> boxes() const { return boxes_; }
  std::span<const Cylinder> cylinders() const { return cylinders_; }

  /// Number of primitives tested for every ray, outside the hierarchy (valid after build()).
  std::size_t always_tested_count() const { return large_.size(); }

 private:
  enum class PrimKind : std::uint8_t { kRect, kBox, kCylinder };
  struct PrimRef {
    PrimKind kind;
    std::uint32_t index;  // into the vector of that kind
  };
  struct Node {
    Aabb box;
    std::uint32_t left_or_first = 0;  // inner: left child; leaf: first index into order_
    std::uint32_t count = 0;          // 0 for inner nodes, else number of primitives
    std::uint32_t right = 0;          // inner: right child
  };

  std::uint32_t add_ref(PrimKind kind, std::size_t index);
  /// Exact test of one primitive; on a hit with distance in (t_min, t_max) fills distance/normal/
  /// reflectivity of hit and returns true.
  bool intersect_primitive(std::uint32_t id, const Ray& ray, double t_min, double t_max,
                           Hit& hit) const;
  /// Tests one primitive against the current best hit (ties go to the lower id).
  void test_primitive(std::uint32_t id, const Ray& ray, double t_min, double& best_t, bool& found,
                      Hit& best) const;
  std::uint32_t build_node(std::uint32_t first, std::uint32_t count, int depth,
                           std::vector<Eigen::Vector3d>& centroids);

  // Primitive storage and the hierarchy (kept as plain vectors so the Scene is copyable).
  std::vector<Rect> rects_;
  std::vector<Box> boxes_;
  std::vector<Cylinder> cylinders_;
  std::vector<PrimRef> prims_;        // by primitive id
  std::vector<Aabb> prim_bounds_;     // by primitive id
  std::vector<Node> nodes_;           // nodes_[0] is the root (when not empty)
  std::vector<std::uint32_t> order_;  // primitive ids in leaf order
  std::vector<std::uint32_t> large_;  // primitive ids tested for every ray
  bool built_ = false;
};

/// Exact ray tests of a single primitive, as Scene uses them: the nearest hit with distance in
/// (t_min, t_max); from inside a box or a cylinder, where the ray leaves it. The primitive must be
/// sanitised as Scene::add does (unit axes, non-negative extents).
bool intersect_primitive(const Box& box, const Ray& ray, double t_min, double t_max, Hit& hit);
bool intersect_primitive(const Cylinder& cylinder, const Ray& ray, double t_min, double t_max,
                         Hit& hit);

enum class SceneKind { kStreet, kRoom, kCorridor, kField, kTunnel, kHighway };

/// Parses "street", "room", "corridor", "field", "tunnel", "highway"; false on anything else.
bool parse_scene_kind(std::string_view name, SceneKind& out);
std::string_view scene_kind_name(SceneKind kind);

struct SceneConfig {
  SceneKind kind = SceneKind::kStreet;
  std::uint64_t seed = 1;
  /// No object is placed closer than this to the sensor path (horizontal distance) [m].
  double clearance_m = 2.0;
};

/// Generates a scene around a sensor path (world positions sampled along the trajectory, e.g.
/// every 0.5 m). The scene is built so the whole path lies inside it and free of obstacles:
///  - street: ground, building facades along both sides of the path with gaps between buildings,
///    poles, parked cars at the kerb, trees (trunk + crown);
///  - room: floor, ceiling, four walls enclosing the path with margin, furniture, pillars;
///  - corridor: a long corridor (floor, ceiling, two walls, end walls) along the path's principal
///    axis, nearly featureless along it (sparse door frames only): a degenerate case;
///  - field: open ground and a few sparse objects;
///  - tunnel: a uniform two-lane tunnel (road, walls, vault) following the path, with niches,
///    signs, lamps and cross-passages only every 40-80 m;
///  - highway: a dual carriageway (guard rail, median barrier, light poles every ~60 m, sparse
///    gantries, signs and trees).
/// Heights: street/field ground lies 1.8 m (sensor height) below the lowest path point; when the
/// path height varies by more than 0.5 m the ground is tiled along the path, 1.8 m below its
/// smoothed height. Room/corridor floors lie 1.5 m below the lowest path point, ceilings at least
/// 0.5 m above the highest. Every primitive except the horizontal ground/floor/ceiling planes
/// keeps config.clearance_m horizontally from every path point (and from the path polyline).
/// Non-finite path points are ignored; an empty path counts as one point at (0, 0, 1.8).
/// Generation is O(primitives + path length) using a spatial hash of the path.
/// The same config and path always produce the same scene. build() has been called on the result.
Scene generate_scene(const SceneConfig& config, std::span<const Eigen::Vector3d> path_world);

}  // namespace liod::sim
