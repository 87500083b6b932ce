#pragma once
/// @file scene_builder.hpp
/// Internal to liod_sim: the building blocks of the procedural scene generators (seeded random
/// numbers, footprints, the clearance index of the sensor path, the occupancy of placed objects,
/// the guide path and the Builder that commits objects to a scene).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <random>
#include <span>
#include <unordered_map>
#include <vector>

#include "liod/sim/scene.hpp"
#include "liod/sim/world.hpp"

namespace liod::sim::detail {

/// Street/field: the path runs this high above the ground [m].
inline constexpr double kSensorHeight_m = 1.8;
/// Room/corridor: the floor lies this far below the lowest path point [m].
inline constexpr double kHandheldHeight_m = 1.5;
/// Spacing of the resampled guide path along which objects are placed [m].
inline constexpr double kGuideStep_m = 1.0;
/// The path is densified to at most this spacing for the clearance index [m].
inline constexpr double kDenseStep_m = 0.2;
/// Upper bound on densified path points (keeps memory bounded for absurd inputs).
inline constexpr std::size_t kMaxDensePoints = 2'000'000;
/// A path whose height varies by more than this gets ground tiles following it [m].
inline constexpr double kFlatGroundTolerance_m = 0.5;
/// Street/field: the guide path extends this far beyond both path ends [m].
inline constexpr double kGuideExtension_m = 100.0;
/// The ground reaches this far beyond the guide path's bounding box [m].
inline constexpr double kGroundMargin_m = 500.0;
inline constexpr float kAsphaltReflectivity = 0.1F;
inline constexpr float kSignReflectivity = 0.9F;
/// Tunnel: the guide reaches this far beyond the path, so its ends lie beyond every LiDAR's range.
inline constexpr double kTunnelGuideExtension_m = 250.0;
/// Foliage extinction coefficients (mean free path = 1 / value) [1/m].
inline constexpr double kCanopyExtinction_per_m = 1.5;
inline constexpr double kBushExtinction_per_m = 3.0;
inline constexpr double kGrassExtinction_per_m = 5.0;

/// Deterministic uniform numbers: std::mt19937_64 is fully specified by the standard and the
/// bits-to-double mapping is fixed here, so the same seed gives the same scene on any platform.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  float uniform_f(double lo, double hi) { return static_cast<float>(uniform(lo, hi)); }
  bool chance(double p) { return uniform() < p; }
  /// Uniform integer in [lo, hi].
  int integer(int lo, int hi) {
    const int v = lo + static_cast<int>(uniform() * (hi - lo + 1));
    return std::min(v, hi);
  }
  double sign() { return chance(0.5) ? 1.0 : -1.0; }

 private:
  std::mt19937_64 engine_;
};

inline Eigen::Vector2d perp(const Eigen::Vector2d& u) {
  return {-u.y(), u.x()};
}

/// A horizontal footprint: an oriented rectangle or a disc, in world xy [m].
struct Shape2 {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  Eigen::Vector2d axis_u = Eigen::Vector2d::UnitX();  ///< unit; axis_v = perp(axis_u)
  double half_u = 0.0;
  double half_v = 0.0;
  bool is_disc = false;  ///< then half_u == half_v == radius

  static Shape2 disc(const Eigen::Vector2d& c, double r) { return {c, {1.0, 0.0}, r, r, true}; }

  /// Horizontal distance from p to the shape (0 inside).
  double distance(const Eigen::Vector2d& p) const {
    const Eigen::Vector2d d = p - center;
    if (is_disc) return std::max(0.0, d.norm() - half_u);
    const double du = std::abs(d.dot(axis_u)) - half_u;
    const double dv = std::abs(d.dot(perp(axis_u))) - half_v;
    return std::hypot(std::max(du, 0.0), std::max(dv, 0.0));
  }

  Eigen::Vector2d aabb_half() const {
    return axis_u.cwiseAbs() * half_u + perp(axis_u).cwiseAbs() * half_v;
  }
};

/// Separating-axis test of two footprints inflated by gap/2 each (discs count as squares).
inline bool overlap(const Shape2& a, const Shape2& b, double gap) {
  const Eigen::Vector2d d = b.center - a.center;
  const auto radius = [gap](const Shape2& s, const Eigen::Vector2d& axis) {
    return (s.half_u + 0.5 * gap) * std::abs(s.axis_u.dot(axis)) +
           (s.half_v + 0.5 * gap) * std::abs(perp(s.axis_u).dot(axis));
  };
  for (const Eigen::Vector2d& axis : {a.axis_u, perp(a.axis_u), b.axis_u, perp(b.axis_u)}) {
    if (std::abs(d.dot(axis)) > radius(a, axis) + radius(b, axis)) return false;
  }
  return true;
}

/// Footprint of a box rotated about z only (the generator builds no other); any other rotation
/// gets the conservative axis-aligned footprint of its bounds.
inline Shape2 footprint(const Box& b) {
  const Eigen::Matrix3d R = b.T_world_box.linear();
  const Eigen::Vector2d c = b.T_world_box.translation().head<2>();
  if (std::abs(R(2, 2) - 1.0) < 1e-9) {
    return {c, R.col(0).head<2>().normalized(), b.half_extents.x(), b.half_extents.y(), false};
  }
  const Eigen::Vector3d e = R.cwiseAbs() * b.half_extents;
  return {c, {1.0, 0.0}, e.x(), e.y(), false};
}

inline Shape2 footprint(const Cylinder& c) {
  const Eigen::Vector2d base = c.base_center.head<2>();
  if (std::abs(c.axis.z()) > 1.0 - 1e-12) return Shape2::disc(base, c.radius);
  const Eigen::Vector2d top = (c.base_center + c.height * c.axis).head<2>();
  const Eigen::Vector2d lo = base.cwiseMin(top).array() - c.radius;
  const Eigen::Vector2d hi = base.cwiseMax(top).array() + c.radius;
  return {0.5 * (lo + hi), {1.0, 0.0}, 0.5 * (hi.x() - lo.x()), 0.5 * (hi.y() - lo.y()), false};
}

inline std::uint64_t cell_key(std::int64_t ix, std::int64_t iy) {
  return (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffU);
}

/// Uniform grid hash over the xy plane holding items of type T.
template <typename T>
class Grid2 {
 public:
  explicit Grid2(double cell_m) : cell_m_(cell_m) {}

  std::int64_t index(double v) const { return static_cast<std::int64_t>(std::floor(v / cell_m_)); }

  void insert(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, const T& item) {
    for (std::int64_t ix = index(lo.x()); ix <= index(hi.x()); ++ix) {
      for (std::int64_t iy = index(lo.y()); iy <= index(hi.y()); ++iy) {
        cells_[cell_key(ix, iy)].push_back(item);
      }
    }
  }

  /// Calls visit(item) for every item in cells overlapping [lo, hi] until it returns false;
  /// returns false if stopped.
  template <typename F>
  bool visit(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, F&& visit_item) const {
    for (std::int64_t ix = index(lo.x()); ix <= index(hi.x()); ++ix) {
      for (std::int64_t iy = index(lo.y()); iy <= index(hi.y()); ++iy) {
        const auto it = cells_.find(cell_key(ix, iy));
        if (it == cells_.end()) continue;
        for (const T& item : it->second) {
          if (!visit_item(item)) return false;
        }
      }
    }
    return true;
  }

  /// Number of cells a query over [lo, hi] would visit.
  double cell_count(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) const {
    return static_cast<double>(index(hi.x()) - index(lo.x()) + 1) *
           static_cast<double>(index(hi.y()) - index(lo.y()) + 1);
  }

 private:
  double cell_m_;
  std::unordered_map<std::uint64_t, std::vector<T>> cells_;
};

/// Spatial hash of the (densified) sensor path for horizontal clearance queries.
class PathIndex {
 public:
  PathIndex(std::span<const Eigen::Vector3d> path, double clearance_m)
      : grid_(std::max(clearance_m, 1.0)) {
    double length = 0.0;
    for (std::size_t i = 1; i < path.size(); ++i) {
      length += (path[i] - path[i - 1]).head<2>().norm();
    }
    const double step = std::max(kDenseStep_m, length / static_cast<double>(kMaxDensePoints));
    pad_m_ = 0.5 * step;
    const auto add = [this](const Eigen::Vector2d& p) {
      points_.push_back(p);
      grid_.insert(p, p, p);
    };
    for (std::size_t i = 0; i < path.size(); ++i) {
      const Eigen::Vector2d b = path[i].head<2>();
      if (i > 0) {
        const Eigen::Vector2d a = path[i - 1].head<2>();
        const auto n = static_cast<int>(std::ceil((b - a).norm() / step));
        for (int k = 1; k < n; ++k) add(a + (b - a) * (static_cast<double>(k) / n));
      }
      add(b);
    }
  }

  /// True when every path point (and every point of the path polyline) is at least clearance_m
  /// away from the shape horizontally.
  bool clear(const Shape2& shape, double clearance_m) const {
    const double limit = clearance_m + pad_m_;
    const Eigen::Vector2d reach = shape.aabb_half().array() + limit;
    const Eigen::Vector2d lo = shape.center - reach;
    const Eigen::Vector2d hi = shape.center + reach;
    const auto far_enough = [&](const Eigen::Vector2d& p) { return shape.distance(p) >= limit; };
    if (grid_.cell_count(lo, hi) > static_cast<double>(points_.size())) {
      return std::all_of(points_.begin(), points_.end(), far_enough);
    }
    return grid_.visit(lo, hi, far_enough);
  }

 private:
  Grid2<Eigen::Vector2d> grid_;
  std::vector<Eigen::Vector2d> points_;
  double pad_m_ = 0.0;
};

/// Footprints of the objects placed so far, so new objects do not intersect old ones.
class Occupancy {
 public:
  Occupancy() : grid_(8.0) {}

  bool free(const Shape2& shape, double gap_m) const {
    const Eigen::Vector2d reach = shape.aabb_half().array() + gap_m;
    return grid_.visit(shape.center - reach, shape.center + reach,
                       [&](std::uint32_t i) { return !overlap(shape, shapes_[i], gap_m); });
  }

  void insert(const Shape2& shape) {
    const Eigen::Vector2d reach = shape.aabb_half();
    grid_.insert(shape.center - reach, shape.center + reach,
                 static_cast<std::uint32_t>(shapes_.size()));
    shapes_.push_back(shape);
  }

 private:
  Grid2<std::uint32_t> grid_;
  std::vector<Shape2> shapes_;
};

/// One resampled point of the guide path with its horizontal frame.
struct GuideSample {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector2d tangent = Eigen::Vector2d::UnitX();  ///< unit, horizontal
  double ground_z = 0.0;                               ///< ground height under p [m]

  Eigen::Vector2d left() const { return perp(tangent); }
  double yaw() const { return std::atan2(tangent.y(), tangent.x()); }
  /// World xy of a point `along` ahead and `lateral` to the left of this sample.
  Eigen::Vector2d offset(double along, double lateral) const {
    return p.head<2>() + along * tangent + lateral * left();
  }
};

/// The sensor path resampled every kGuideStep_m by horizontal arc length, optionally extended
/// straight beyond both ends.
class Guide {
 public:
  Guide(std::span<const Eigen::Vector3d> path, double extension_m) {
    std::vector<Eigen::Vector3d> pts;
    for (const Eigen::Vector3d& p : path) {
      if (pts.empty() || (p - pts.back()).head<2>().norm() > 1e-9) pts.push_back(p);
    }
    if (pts.empty()) pts.emplace_back(Eigen::Vector3d::Zero());
    std::vector<Eigen::Vector3d> resampled{pts.front()};
    double carry = 0.0;  // arc length since the last resampled point
    for (std::size_t i = 1; i < pts.size(); ++i) {
      const Eigen::Vector3d a = pts[i - 1];
      const Eigen::Vector3d b = pts[i];
      const double len = (b - a).head<2>().norm();
      double at = kGuideStep_m - carry;
      while (at <= len) {
        resampled.push_back(a + (b - a) * (at / len));
        at += kGuideStep_m;
      }
      carry = len - (at - kGuideStep_m);
    }
    const auto n = static_cast<int>(resampled.size());
    constexpr int kHalfWindow = 3;  // tangent from samples +-3 m apart
    std::vector<Eigen::Vector2d> tangents(resampled.size(), Eigen::Vector2d::UnitX());
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d d =
          (resampled[static_cast<std::size_t>(std::min(n - 1, i + kHalfWindow))] -
           resampled[static_cast<std::size_t>(std::max(0, i - kHalfWindow))])
              .head<2>();
      if (d.norm() > 1e-9) {
        tangents[static_cast<std::size_t>(i)] = d.normalized();
      } else if (i > 0) {
        tangents[static_cast<std::size_t>(i)] = tangents[static_cast<std::size_t>(i - 1)];
      }
    }
    const auto ext = static_cast<int>(std::ceil(extension_m / kGuideStep_m));
    for (int k = ext; k >= 1; --k) {
      GuideSample s;
      s.tangent = tangents.front();
      s.p = resampled.front();
      s.p.head<2>() -= k * kGuideStep_m * s.tangent;
      samples_.push_back(s);
    }
    for (int i = 0; i < n; ++i) {
      samples_.push_back(
          {resampled[static_cast<std::size_t>(i)], tangents[static_cast<std::size_t>(i)], 0.0});
    }
    for (int k = 1; k <= ext; ++k) {
      GuideSample s;
      s.tangent = tangents.back();
      s.p = resampled.back();
      s.p.head<2>() += k * kGuideStep_m * s.tangent;
      samples_.push_back(s);
    }
  }

  double length() const { return kGuideStep_m * static_cast<double>(samples_.size() - 1); }
  /// The samples as lane points (with their ground heights), for agents.
  std::shared_ptr<const std::vector<LanePoint>> lanes() const {
    auto out = std::make_shared<std::vector<LanePoint>>();
    out->reserve(samples_.size());
    for (const GuideSample& g : samples_) out->push_back({g.p.head<2>(), g.tangent, g.ground_z});
    return out;
  }
  std::size_t size() const { return samples_.size(); }
  const GuideSample& operator[](std::size_t i) const { return samples_[i]; }
  GuideSample& operator[](std::size_t i) { return samples_[i]; }
  /// Sample nearest to arc length s (clamped to the guide).
  const GuideSample& at(double s) const {
    const double i =
        std::clamp(std::round(s / kGuideStep_m), 0.0, static_cast<double>(samples_.size() - 1));
    return samples_[static_cast<std::size_t>(i)];
  }

 private:
  std::vector<GuideSample> samples_;
};

inline Box make_box(const Eigen::Vector2d& center_xy, double z_bottom, double z_top, double yaw,
                    double half_u, double half_v, float reflectivity) {
  Box b;
  b.T_world_box = Eigen::Translation3d(center_xy.x(), center_xy.y(), 0.5 * (z_bottom + z_top)) *
                  Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
  b.half_extents = {half_u, half_v, 0.5 * (z_top - z_bottom)};
  b.material.reflectivity = reflectivity;
  return b;
}

inline Cylinder make_post(const Eigen::Vector2d& xy, double z_bottom, double height, double radius,
                          float reflectivity) {
  Cylinder c;
  c.base_center = {xy.x(), xy.y(), z_bottom};
  c.axis = Eigen::Vector3d::UnitZ();
  c.radius = radius;
  c.height = height;
  c.material.reflectivity = reflectivity;
  return c;
}

/// A compound object added all-or-nothing.
struct Object {
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
  /// Foliage volumes of the object (not in the static scene), all of one kind.
  std::vector<Box> foliage_boxes;
  std::vector<Cylinder> foliage_cylinders;
  FoliageVolume foliage;
};

/// Adds objects to the scene only where they keep the clearance and do not overlap others.
class Builder {
 public:
  Builder(const SceneConfig& config, std::span<const Eigen::Vector3d> path,
          const WorldConfig& world_config = {})
      : rng(config.seed),
        world(world_config),
        effects_rng(config.seed ^ 0x574F524C44ULL),  // "WORLD"
        clearance_m_(std::max(0.0, config.clearance_m)),
        index_(path, clearance_m_) {}

  /// Adds o when every part keeps the clearance from the path and (when exclusive) its parts do
  /// not overlap earlier exclusive objects by less than gap_m. Returns whether it was added.
  bool commit(const Object& o, bool exclusive = true, double gap_m = 0.3) {
    std::vector<Shape2> shapes;
    for (const Box& b : o.boxes) shapes.push_back(footprint(b));
    for (const Cylinder& c : o.cylinders) shapes.push_back(footprint(c));
    for (const Box& b : o.foliage_boxes) shapes.push_back(footprint(b));
    for (const Cylinder& c : o.foliage_cylinders) shapes.push_back(footprint(c));
    for (const Shape2& s : shapes) {
      if (!index_.clear(s, clearance_m_)) return false;
      if (exclusive && !occupancy_.free(s, gap_m)) return false;
    }
    for (const Box& b : o.boxes) scene.add(b);
    for (const Cylinder& c : o.cylinders) scene.add(c);
    for (const Box& b : o.foliage_boxes) add_foliage(b, o.foliage);
    for (const Cylinder& c : o.foliage_cylinders) add_foliage(c, o.foliage);
    if (exclusive) {
      for (const Shape2& s : shapes) occupancy_.insert(s);
    }
    return true;
  }

  double clearance_m() const { return clearance_m_; }
  /// True when the shape keeps gap_m horizontally from the whole path.
  bool clear_of_path(const Shape2& shape, double gap_m) const { return index_.clear(shape, gap_m); }
  /// True when the shape does not overlap an exclusive object by less than gap_m.
  bool free(const Shape2& shape, double gap_m) const { return occupancy_.free(shape, gap_m); }
  void occupy(const Shape2& shape) { occupancy_.insert(shape); }
  bool foliage_on() const { return world.foliage > 0.0; }

  template <typename Primitive>
  void add_foliage(const Primitive& p, const FoliageVolume& v) {
    effects.foliage.add(p);
    effects.foliage_volumes.push_back(v);
  }

  Scene scene;
  Random rng;
  WorldConfig world;
  /// The effects' own random stream, so the static layout does not depend on them.
  Random effects_rng;
  WorldEffects effects;
  std::vector<SceneFeature> features;

 private:
  double clearance_m_;
  PathIndex index_;
  Occupancy occupancy_;
};

/// Finite path points only.
inline std::vector<Eigen::Vector3d> sanitize(std::span<const Eigen::Vector3d> path) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(path.size());
  for (const Eigen::Vector3d& p : path) {
    if (p.allFinite()) out.push_back(p);
  }
  if (out.empty()) out.emplace_back(0.0, 0.0, kSensorHeight_m);
  return out;
}

struct Extent {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = -Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
};

inline Extent extent_of(std::span<const Eigen::Vector3d> pts) {
  Extent e;
  for (const Eigen::Vector3d& p : pts) {
    e.min = e.min.cwiseMin(p);
    e.max = e.max.cwiseMax(p);
  }
  return e;
}

inline Rect horizontal_rect(const Eigen::Vector3d& center, double half_x, double half_y,
                            float reflectivity) {
  Rect r;
  r.center = center;
  r.axis_u = Eigen::Vector3d::UnitX();
  r.axis_v = Eigen::Vector3d::UnitY();
  r.half_u = half_x;
  r.half_v = half_y;
  r.material.reflectivity = reflectivity;
  return r;
}

/// Ground under the guide: one plane for a flat path, otherwise tiles following the (smoothed)
/// path height plus a lower base plane filling any gaps. Sets ground_z of every guide sample and
/// records the ground primitives in b.effects.rough_ground.ground_ids.
void add_ground(Builder& b, Guide& guide, const Extent& path_extent, double ground_half_width_m);
/// A tree (trunk and crown; the crown is a foliage volume when foliage is on).
void add_tree(Builder& b, const Eigen::Vector2d& xy, double ground_z);

/// Tunnel and highway scenes (scene_roads.cpp).
void generate_tunnel(Builder& b, Guide& guide, const Extent& path_extent);
void generate_highway(Builder& b, Guide& guide, const Extent& path_extent);

/// Floor bands, piers, balconies and ground-floor pillars on the road-facing facade of a
/// building whose facade lies `offset` to the `side` of guide sample g, `length` long and
/// `height` high (world_effects.cpp; draws from b.effects_rng).
void add_facade_relief(Builder& b, const GuideSample& g, double side, double offset, double length,
                       double height, float reflectivity);
/// Agents, bushes, grass and the rough ground of b.world (world_effects.cpp; draws from
/// b.effects_rng only). `guide` may be empty (room, corridor: no agents nor vegetation).
void add_world_effects(Builder& b, SceneKind kind,
                       const std::shared_ptr<const std::vector<LanePoint>>& guide,
                       double path_start_s_m, std::span<const Eigen::Vector3d> path,
                       std::span<const StampNs> path_times);

}  // namespace liod::sim::detail
