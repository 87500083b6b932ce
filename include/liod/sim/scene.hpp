#pragma once
/// @file scene.hpp
/// Procedural, seeded 3-D scenes built from rectangles (bounded planes), oriented boxes and capped
/// cylinders, with exact ray casting accelerated by a bounding-volume hierarchy.
/// All coordinates are in the world frame (z up, metres). A built Scene is immutable, and
/// intersect() is thread-safe.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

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

class Scene {
 public:
  /// Each add returns the primitive id. Adding after build() invalidates the hierarchy until the
  /// next build().
  std::uint32_t add(const Rect& r);
  std::uint32_t add(const Box& b);
  std::uint32_t add(const Cylinder& c);

  /// Builds the bounding-volume hierarchy. Must be called before intersect().
  void build();

  /// Nearest intersection with distance in (t_min, t_max). Exact for every primitive kind.
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const;

  std::size_t size() const;
  Aabb bounds() const;

 private:
  // Primitive storage and the hierarchy (kept as plain vectors so the Scene is copyable).
  std::vector<Rect> rects_;
  std::vector<Box> boxes_;
  std::vector<Cylinder> cylinders_;
  struct PrimRef {
    std::uint8_t kind;   // 0 rect, 1 box, 2 cylinder
    std::uint32_t index;  // into the vector of that kind
  };
  std::vector<PrimRef> prims_;  // by primitive id
  struct Node {
    Aabb box;
    std::uint32_t left_or_first = 0;  // inner: left child; leaf: first index into order_
    std::uint32_t count = 0;          // 0 for inner nodes, else number of primitives
    std::uint32_t right = 0;          // inner: right child
  };
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> order_;  // primitive ids in leaf order
  bool built_ = false;
};

enum class SceneKind { kStreet, kRoom, kCorridor, kField };

/// Parses "street", "room", "corridor", "field"; false on anything else.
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
///  - field: open ground and a few sparse objects.
/// The same config and path always produce the same scene. build() has been called on the result.
Scene generate_scene(const SceneConfig& config, std::span<const Eigen::Vector3d> path_world);

}  // namespace liod::sim
