/// @file scene_generator.cpp
/// Procedural scenes (street, room, corridor, field) built around a sensor path.

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <unordered_map>
#include <utility>
#include <vector>

#include "liod/sim/scene.hpp"

namespace liod::sim {
namespace {

/// Street/field: the path runs this high above the ground [m].
constexpr double kSensorHeight_m = 1.8;
/// Room/corridor: the floor lies this far below the lowest path point [m].
constexpr double kHandheldHeight_m = 1.5;
/// Spacing of the resampled guide path along which objects are placed [m].
constexpr double kGuideStep_m = 1.0;
/// The path is densified to at most this spacing for the clearance index [m].
constexpr double kDenseStep_m = 0.2;
/// Upper bound on densified path points (keeps memory bounded for absurd inputs).
constexpr std::size_t kMaxDensePoints = 2'000'000;
/// A path whose height varies by more than this gets ground tiles following it [m].
constexpr double kFlatGroundTolerance_m = 0.5;
/// Street/field: the guide path extends this far beyond both path ends [m].
constexpr double kGuideExtension_m = 100.0;
/// The ground reaches this far beyond the guide path's bounding box [m].
constexpr double kGroundMargin_m = 500.0;
constexpr float kAsphaltReflectivity = 0.1F;
constexpr float kSignReflectivity = 0.9F;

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

Eigen::Vector2d perp(const Eigen::Vector2d& u) {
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
bool overlap(const Shape2& a, const Shape2& b, double gap) {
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
Shape2 footprint(const Box& b) {
  const Eigen::Matrix3d R = b.T_world_box.linear();
  const Eigen::Vector2d c = b.T_world_box.translation().head<2>();
  if (std::abs(R(2, 2) - 1.0) < 1e-9) {
    return {c, R.col(0).head<2>().normalized(), b.half_extents.x(), b.half_extents.y(), false};
  }
  const Eigen::Vector3d e = R.cwiseAbs() * b.half_extents;
  return {c, {1.0, 0.0}, e.x(), e.y(), false};
}

Shape2 footprint(const Cylinder& c) {
  const Eigen::Vector2d base = c.base_center.head<2>();
  if (std::abs(c.axis.z()) > 1.0 - 1e-12) return Shape2::disc(base, c.radius);
  const Eigen::Vector2d top = (c.base_center + c.height * c.axis).head<2>();
  const Eigen::Vector2d lo = base.cwiseMin(top).array() - c.radius;
  const Eigen::Vector2d hi = base.cwiseMax(top).array() + c.radius;
  return {0.5 * (lo + hi), {1.0, 0.0}, 0.5 * (hi.x() - lo.x()), 0.5 * (hi.y() - lo.y()), false};
}

std::uint64_t cell_key(std::int64_t ix, std::int64_t iy) {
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

Box make_box(const Eigen::Vector2d& center_xy, double z_bottom, double z_top, double yaw,
             double half_u, double half_v, float reflectivity) {
  Box b;
  b.T_world_box = Eigen::Translation3d(center_xy.x(), center_xy.y(), 0.5 * (z_bottom + z_top)) *
                  Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
  b.half_extents = {half_u, half_v, 0.5 * (z_top - z_bottom)};
  b.material.reflectivity = reflectivity;
  return b;
}

Cylinder make_post(const Eigen::Vector2d& xy, double z_bottom, double height, double radius,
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
};

/// Adds objects to the scene only where they keep the clearance and do not overlap others.
class Builder {
 public:
  Builder(const SceneConfig& config, std::span<const Eigen::Vector3d> path)
      : rng(config.seed),
        clearance_m_(std::max(0.0, config.clearance_m)),
        index_(path, clearance_m_) {}

  /// Adds o when every part keeps the clearance from the path and (when exclusive) its parts do
  /// not overlap earlier exclusive objects by less than gap_m. Returns whether it was added.
  bool commit(const Object& o, bool exclusive = true, double gap_m = 0.3) {
    std::vector<Shape2> shapes;
    for (const Box& b : o.boxes) shapes.push_back(footprint(b));
    for (const Cylinder& c : o.cylinders) shapes.push_back(footprint(c));
    for (const Shape2& s : shapes) {
      if (!index_.clear(s, clearance_m_)) return false;
      if (exclusive && !occupancy_.free(s, gap_m)) return false;
    }
    for (const Box& b : o.boxes) scene.add(b);
    for (const Cylinder& c : o.cylinders) scene.add(c);
    if (exclusive) {
      for (const Shape2& s : shapes) occupancy_.insert(s);
    }
    return true;
  }

  double clearance_m() const { return clearance_m_; }

  Scene scene;
  Random rng;

 private:
  double clearance_m_;
  PathIndex index_;
  Occupancy occupancy_;
};

/// Finite path points only.
std::vector<Eigen::Vector3d> sanitize(std::span<const Eigen::Vector3d> path) {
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

Extent extent_of(std::span<const Eigen::Vector3d> pts) {
  Extent e;
  for (const Eigen::Vector3d& p : pts) {
    e.min = e.min.cwiseMin(p);
    e.max = e.max.cwiseMax(p);
  }
  return e;
}

Rect horizontal_rect(const Eigen::Vector3d& center, double half_x, double half_y,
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
/// path height plus a lower base plane filling any gaps. Sets ground_z of every guide sample.
void add_ground(Builder& b, Guide& guide, const Extent& path_extent, double ground_half_width_m) {
  const bool flat = path_extent.max.z() - path_extent.min.z() <= kFlatGroundTolerance_m;
  std::vector<Eigen::Vector3d> guide_pts;
  for (std::size_t i = 0; i < guide.size(); ++i) guide_pts.push_back(guide[i].p);
  const Extent ge = extent_of(guide_pts);
  const Eigen::Vector2d c = 0.5 * (ge.min + ge.max).head<2>();
  const Eigen::Vector2d half = 0.5 * (ge.max - ge.min).head<2>().array() + kGroundMargin_m;
  const double flat_z = path_extent.min.z() - kSensorHeight_m;
  if (flat) {
    for (std::size_t i = 0; i < guide.size(); ++i) guide[i].ground_z = flat_z;
    b.scene.add(horizontal_rect({c.x(), c.y(), flat_z}, half.x(), half.y(), kAsphaltReflectivity));
    return;
  }
  constexpr int kSmoothHalfWindow = 10;  // moving average over +-10 m
  const auto n = static_cast<int>(guide.size());
  double min_ground = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    int count = 0;
    for (int k = std::max(0, i - kSmoothHalfWindow); k <= std::min(n - 1, i + kSmoothHalfWindow);
         ++k) {
      sum += guide[static_cast<std::size_t>(k)].p.z();
      ++count;
    }
    guide[static_cast<std::size_t>(i)].ground_z = sum / count - kSensorHeight_m;
    min_ground = std::min(min_ground, guide[static_cast<std::size_t>(i)].ground_z);
  }
  constexpr int kTileSamples = 20;  // 20 m tiles
  for (int i0 = 0; i0 < n - 1; i0 += kTileSamples) {
    const int i1 = std::min(n - 1, i0 + kTileSamples);
    const GuideSample& a = guide[static_cast<std::size_t>(i0)];
    const GuideSample& e = guide[static_cast<std::size_t>(i1)];
    const Eigen::Vector3d pa(a.p.x(), a.p.y(), a.ground_z);
    const Eigen::Vector3d pe(e.p.x(), e.p.y(), e.ground_z);
    const Eigen::Vector3d d = pe - pa;
    if (d.head<2>().norm() < 1e-6) continue;
    Rect r;
    r.center = 0.5 * (pa + pe);
    r.axis_u = d.normalized();
    const Eigen::Vector2d side = perp(d.head<2>().normalized());
    r.axis_v = {side.x(), side.y(), 0.0};
    r.half_u = 0.5 * d.norm() + 1.0;  // overlap neighbours a little
    r.half_v = ground_half_width_m;
    r.material.reflectivity = kAsphaltReflectivity;
    b.scene.add(r);
  }
  constexpr double kBaseDrop_m = 0.3;
  b.scene.add(horizontal_rect({c.x(), c.y(), min_ground - kBaseDrop_m}, half.x(), half.y(),
                              kAsphaltReflectivity));
}

void add_tree(Builder& b, const Eigen::Vector2d& xy, double ground_z) {
  Random& rng = b.rng;
  Object tree;
  const double trunk_h = rng.uniform(2.0, 4.0);
  tree.cylinders.push_back(make_post(xy, ground_z - 0.2, trunk_h + 0.2, rng.uniform(0.12, 0.3),
                                     rng.uniform_f(0.25, 0.4)));
  const double crown_bottom = ground_z + trunk_h - 0.3;
  const double crown_h = rng.uniform(2.0, 4.5);
  const float foliage = rng.uniform_f(0.4, 0.6);
  if (rng.chance(0.5)) {
    const double r = rng.uniform(1.2, 2.5);
    Cylinder crown = make_post(xy, crown_bottom, crown_h, r, foliage);
    tree.cylinders.push_back(crown);
  } else {
    tree.boxes.push_back(make_box(xy, crown_bottom, crown_bottom + crown_h,
                                  rng.uniform(0.0, std::numbers::pi), rng.uniform(1.0, 2.0),
                                  rng.uniform(1.0, 2.0), foliage));
  }
  b.commit(tree);
}

/// Street: facades, poles, parked cars and trees along both sides of the guide.
void generate_street(Builder& b, Guide& guide, const Extent& path_extent) {
  Random& rng = b.rng;
  // Everything moves outwards when the requested clearance exceeds the 2 m the layout assumes.
  const double shift = std::max(0.0, b.clearance_m() - 2.0);
  const double car_lateral = 3.1 + shift;   // parked cars: inner edge 2.2 m from the lane
  const double pole_lateral = 4.5 + shift;  // just behind the kerb at 4.0 m
  add_ground(b, guide, path_extent, 45.0 + shift);
  const double s_end = guide.length();

  for (const double side : {1.0, -1.0}) {
    // Buildings with gaps; trees in the gaps.
    double s = rng.uniform(0.0, 15.0);
    double prev_end = 0.0;
    while (s < s_end) {
      double length = rng.uniform(10.0, 40.0);
      const double offset = rng.uniform(6.0, 12.0) + shift;
      const double depth = rng.uniform(8.0, 20.0);
      const double height = rng.uniform(8.0, 30.0);
      const float facade = rng.uniform_f(0.3, 0.7);
      const bool with_sign = rng.chance(0.3);
      bool placed = false;
      while (!placed && length >= 8.0 && s + length <= s_end) {
        const GuideSample& g = guide.at(s + 0.5 * length);
        Object building;
        building.boxes.push_back(make_box(g.offset(0.0, side * (offset + 0.5 * depth)),
                                          g.ground_z - 1.0, g.ground_z + height, g.yaw(),
                                          0.5 * length, 0.5 * depth, facade));
        if (with_sign) {
          // A shop sign on the facade: highly reflective, 10 cm proud of the wall.
          const double sign_half = std::min(0.4 * length, 3.0);
          building.boxes.push_back(make_box(g.offset(0.0, side * (offset - 0.05)), g.ground_z + 3.0,
                                            g.ground_z + 3.8, g.yaw(), sign_half, 0.05,
                                            kSignReflectivity));
        }
        placed = b.commit(building, true, 0.5);
        if (!placed) length *= 0.6;
      }
      if (placed) {
        const double gap = s - prev_end;
        const int trees = std::min(2, static_cast<int>(gap / 5.0));
        for (int k = 0; k < trees; ++k) {
          const double st = prev_end + gap * (k + 1.0) / (trees + 1.0);
          const GuideSample& g = guide.at(st);
          add_tree(b, g.offset(0.0, side * (rng.uniform(6.0, 9.0) + shift)), g.ground_z);
        }
        prev_end = s + length;
        s += length + rng.uniform(3.0, 15.0);
      } else {
        s += rng.uniform(3.0, 8.0);
      }
    }

    // Poles at the kerb, some with a sign or a lamp arm.
    s = rng.uniform(0.0, 20.0);
    while (s < s_end) {
      const GuideSample& g = guide.at(s);
      const double r = rng.uniform(0.1, 0.2);
      const double h = rng.uniform(4.0, 8.0);
      Object pole;
      pole.cylinders.push_back(make_post(g.offset(0.0, side * pole_lateral), g.ground_z - 0.2,
                                         h + 0.2, r, rng.uniform_f(0.35, 0.55)));
      const double extra = rng.uniform();
      if (extra < 0.35) {
        const double z = g.ground_z + rng.uniform(2.2, 3.2);
        pole.boxes.push_back(make_box(g.offset(0.0, side * (pole_lateral - r - 0.04)), z, z + 0.6,
                                      g.yaw(), 0.35, 0.03, kSignReflectivity));
      } else if (extra < 0.65) {
        const double arm = 1.4;
        pole.boxes.push_back(make_box(g.offset(0.0, side * (pole_lateral - 0.5 * arm)),
                                      g.ground_z + h - 0.1, g.ground_z + h, g.yaw(), 0.06,
                                      0.5 * arm, 0.5F));
      }
      b.commit(pole);
      s += rng.uniform(20.0, 40.0);
    }

    // Parked cars in stretches of one to four.
    s = rng.uniform(0.0, 20.0);
    while (s < s_end) {
      if (!rng.chance(0.55)) {
        s += rng.uniform(10.0, 40.0);
        continue;
      }
      const int cars = rng.integer(1, 4);
      for (int k = 0; k < cars && s < s_end; ++k) {
        const GuideSample& g = guide.at(s);
        const double yaw = g.yaw() + rng.uniform(-0.03, 0.03);
        const float paint = rng.uniform_f(0.15, 0.8);
        const double half_len = rng.uniform(2.1, 2.45);
        const double half_w = rng.uniform(0.85, 0.95);
        const Eigen::Vector2d c = g.offset(0.0, side * car_lateral);
        Object car;
        if (rng.chance(0.6)) {
          car.boxes.push_back(
              make_box(c, g.ground_z + 0.2, g.ground_z + 1.0, yaw, half_len, half_w, paint));
          const Eigen::Vector2d back = -0.3 * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
          car.boxes.push_back(make_box(c + back, g.ground_z + 1.0, g.ground_z + 1.5, yaw,
                                       0.5 * half_len + 0.1, half_w - 0.1, 0.15F));
        } else {
          car.boxes.push_back(make_box(c, g.ground_z + 0.2, g.ground_z + rng.uniform(1.45, 1.9),
                                       yaw, half_len, half_w, paint));
        }
        b.commit(car, true, 0.2);
        s += 2.0 * half_len + rng.uniform(0.8, 2.5);
      }
      s += rng.uniform(5.0, 30.0);
    }
  }
}

/// Field: open ground with rocks, trees and fence segments 10-60 m apart.
void generate_field(Builder& b, Guide& guide, const Extent& path_extent) {
  Random& rng = b.rng;
  add_ground(b, guide, path_extent, 80.0);
  const double s_end = guide.length();
  const double near = b.clearance_m() + 3.0;
  for (const double side : {1.0, -1.0}) {
    double s = rng.uniform(0.0, 30.0);
    while (s < s_end) {
      const GuideSample& g = guide.at(s);
      const Eigen::Vector2d xy = g.offset(0.0, side * rng.uniform(near, near + 40.0));
      const double kind = rng.uniform();
      if (kind < 0.5) {
        Object rock;
        const double h = rng.uniform(0.4, 2.0);
        rock.boxes.push_back(make_box(xy, g.ground_z - 0.3 * h, g.ground_z + 0.7 * h,
                                      rng.uniform(0.0, std::numbers::pi), rng.uniform(0.3, 1.5),
                                      rng.uniform(0.3, 1.5), rng.uniform_f(0.25, 0.5)));
        b.commit(rock);
      } else if (kind < 0.8) {
        add_tree(b, xy, g.ground_z);
      } else {
        Object fence;
        const double yaw = g.yaw() + rng.uniform(-0.3, 0.3);
        const double half_len = 0.5 * rng.uniform(8.0, 25.0);
        const Eigen::Vector2d dir(std::cos(yaw), std::sin(yaw));
        const float wood = rng.uniform_f(0.3, 0.5);
        const int posts = static_cast<int>(std::floor(2.0 * half_len / 2.5)) + 1;
        for (int k = 0; k < posts; ++k) {
          const double along = -half_len + 2.0 * half_len * k / std::max(1, posts - 1);
          fence.cylinders.push_back(make_post(xy + along * dir, g.ground_z - 0.2, 1.4, 0.06, wood));
        }
        for (const double z : {0.45, 0.95}) {
          fence.boxes.push_back(
              make_box(xy, g.ground_z + z, g.ground_z + z + 0.1, yaw, half_len, 0.03, wood));
        }
        b.commit(fence, true, 0.5);
      }
      s += rng.uniform(10.0, 60.0);
    }
  }
}

/// Room: floor, ceiling, four walls enclosing the path with margin, furniture and pillars.
void generate_room(Builder& b, const Extent& pe) {
  Random& rng = b.rng;
  const double margin = std::max(1.0, b.clearance_m() + 0.3);
  Eigen::Vector2d lo = pe.min.head<2>().array() - margin - rng.uniform(0.3, 1.5);
  Eigen::Vector2d hi = pe.max.head<2>().array() + margin + rng.uniform(0.3, 1.5);
  const bool x_long = hi.x() - lo.x() >= hi.y() - lo.y();
  const Eigen::Vector2d min_size = x_long ? Eigen::Vector2d(6.0, 5.0) : Eigen::Vector2d(5.0, 6.0);
  for (int i = 0; i < 2; ++i) {
    const double grow = std::max(0.0, min_size[i] - (hi[i] - lo[i]));
    lo[i] -= 0.5 * grow;
    hi[i] += 0.5 * grow;
  }
  const double floor_z = pe.min.z() - kHandheldHeight_m;
  const double ceiling_z = std::max(floor_z + rng.uniform(3.0, 3.6), pe.max.z() + 0.8);
  const Eigen::Vector2d c = 0.5 * (lo + hi);
  const Eigen::Vector2d half = 0.5 * (hi - lo);
  b.scene.add(
      horizontal_rect({c.x(), c.y(), floor_z}, half.x(), half.y(), rng.uniform_f(0.2, 0.4)));
  b.scene.add(
      horizontal_rect({c.x(), c.y(), ceiling_z}, half.x(), half.y(), rng.uniform_f(0.6, 0.85)));
  constexpr double kWall_m = 0.25;
  const double zb = floor_z - 0.1;
  const double zt = ceiling_z + 0.1;
  // Walls: +x, -x, +y, -y, lying just outside the interior.
  b.scene.add(make_box({hi.x() + 0.5 * kWall_m, c.y()}, zb, zt, 0.0, 0.5 * kWall_m,
                       half.y() + kWall_m, rng.uniform_f(0.5, 0.8)));
  b.scene.add(make_box({lo.x() - 0.5 * kWall_m, c.y()}, zb, zt, 0.0, 0.5 * kWall_m,
                       half.y() + kWall_m, rng.uniform_f(0.5, 0.8)));
  b.scene.add(make_box({c.x(), hi.y() + 0.5 * kWall_m}, zb, zt, 0.0, half.x() + kWall_m,
                       0.5 * kWall_m, rng.uniform_f(0.5, 0.8)));
  b.scene.add(make_box({c.x(), lo.y() - 0.5 * kWall_m}, zb, zt, 0.0, half.x() + kWall_m,
                       0.5 * kWall_m, rng.uniform_f(0.5, 0.8)));

  const double area = 4.0 * half.x() * half.y();
  const int attempts = std::clamp(static_cast<int>(area / 1.5), 10, 2000);
  for (int k = 0; k < attempts; ++k) {
    const double kind = rng.uniform();
    Object item;
    if (kind < 0.4) {
      // Shelf or cabinet with its back against a wall.
      const int wall = rng.integer(0, 3);
      const bool shelf = rng.chance(0.5);
      const double w = shelf ? rng.uniform(0.8, 2.0) : rng.uniform(0.6, 1.2);
      const double d = shelf ? rng.uniform(0.3, 0.5) : rng.uniform(0.45, 0.6);
      const double h = shelf ? rng.uniform(1.6, 2.2) : rng.uniform(0.8, 1.2);
      const bool along_x = wall >= 2;  // walls +-y run along x
      const double extent = along_x ? half.x() : half.y();
      if (extent <= 0.5 * w) continue;
      const double t = rng.uniform(-extent + 0.5 * w, extent - 0.5 * w);
      Eigen::Vector2d p;
      double yaw = 0.0;
      switch (wall) {
        case 0:
          p = {hi.x() - 0.5 * d, c.y() + t};
          yaw = 0.5 * std::numbers::pi;
          break;
        case 1:
          p = {lo.x() + 0.5 * d, c.y() + t};
          yaw = 0.5 * std::numbers::pi;
          break;
        case 2:
          p = {c.x() + t, hi.y() - 0.5 * d};
          break;
        default:
          p = {c.x() + t, lo.y() + 0.5 * d};
          break;
      }
      item.boxes.push_back(
          make_box(p, floor_z, floor_z + h, yaw, 0.5 * w, 0.5 * d, rng.uniform_f(0.2, 0.7)));
    } else {
      const Eigen::Vector2d p(rng.uniform(lo.x() + 0.5, hi.x() - 0.5),
                              rng.uniform(lo.y() + 0.5, hi.y() - 0.5));
      const double yaw = rng.uniform(0.0, std::numbers::pi);
      if (kind < 0.75) {
        // Table: top and four legs.
        const double hu = 0.5 * rng.uniform(1.2, 2.0);
        const double hv = 0.5 * rng.uniform(0.7, 1.0);
        const double top = floor_z + rng.uniform(0.72, 0.76);
        const float wood = rng.uniform_f(0.3, 0.6);
        item.boxes.push_back(make_box(p, top - 0.04, top, yaw, hu, hv, wood));
        const Eigen::Vector2d u(std::cos(yaw), std::sin(yaw));
        for (const double su : {-1.0, 1.0}) {
          for (const double sv : {-1.0, 1.0}) {
            const Eigen::Vector2d leg = p + su * (hu - 0.06) * u + sv * (hv - 0.06) * perp(u);
            item.boxes.push_back(make_box(leg, floor_z, top - 0.04, yaw, 0.025, 0.025, wood));
          }
        }
      } else if (kind < 0.9) {
        item.boxes.push_back(make_box(p, floor_z, floor_z + rng.uniform(0.8, 1.3), yaw,
                                      0.5 * rng.uniform(0.5, 1.2), 0.5 * rng.uniform(0.4, 0.7),
                                      rng.uniform_f(0.2, 0.7)));
      } else {
        item.cylinders.push_back(make_post(p, floor_z, ceiling_z - floor_z, rng.uniform(0.2, 0.4),
                                           rng.uniform_f(0.5, 0.8)));
      }
    }
    const auto inside = [&](const Shape2& f) {
      const Eigen::Vector2d r = f.aabb_half();
      return (f.center - r).cwiseMax(lo) == f.center - r &&
             (f.center + r).cwiseMin(hi) == f.center + r;
    };
    const bool contained = std::all_of(item.boxes.begin(), item.boxes.end(),
                                       [&](const Box& x) { return inside(footprint(x)); }) &&
                           std::all_of(item.cylinders.begin(), item.cylinders.end(),
                                       [&](const Cylinder& x) { return inside(footprint(x)); });
    if (contained) b.commit(item, true, 0.4);
  }
}

/// Corridor along the principal horizontal axis of the path (PCA of path xy), sparse door frames.
void generate_corridor(Builder& b, std::span<const Eigen::Vector3d> path, const Extent& pe) {
  Random& rng = b.rng;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3d& p : path) mean += p.head<2>();
  mean /= static_cast<double>(path.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3d& p : path) {
    const Eigen::Vector2d d = p.head<2>() - mean;
    cov += d * d.transpose();
  }
  Eigen::Vector2d axis = Eigen::Vector2d::UnitX();
  if (cov.norm() > 1e-12) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    axis = eig.eigenvectors().col(1).normalized();  // largest eigenvalue last
  }
  if (axis.x() < 0.0 || (axis.x() == 0.0 && axis.y() < 0.0)) axis = -axis;
  const Eigen::Vector2d side = perp(axis);
  double s_lo = std::numeric_limits<double>::infinity();
  double s_hi = -s_lo;
  double l_lo = s_lo;
  double l_hi = -s_lo;
  for (const Eigen::Vector3d& p : path) {
    const Eigen::Vector2d d = p.head<2>() - mean;
    s_lo = std::min(s_lo, d.dot(axis));
    s_hi = std::max(s_hi, d.dot(axis));
    l_lo = std::min(l_lo, d.dot(side));
    l_hi = std::max(l_hi, d.dot(side));
  }
  constexpr double kFrameDepth_m = 0.05;  // door frames protrude this far from the walls
  const double lateral_margin = b.clearance_m() + kFrameDepth_m + 0.15;
  const double width = std::max(rng.uniform(2.3, 2.7), l_hi - l_lo + 2.0 * lateral_margin);
  // The end walls stand beyond every supported LiDAR's range (200 m), so nothing but the sparse
  // door frames constrains motion along the axis: the degenerate case this scene is for.
  constexpr double kEndWallDistance_m = 220.0;
  const double end_margin = kEndWallDistance_m + rng.uniform(1.0, 4.0);
  const double s0 = s_lo - end_margin;
  const double s1 = s_hi + end_margin;
  const double l_mid = 0.5 * (l_lo + l_hi);
  const double floor_z = pe.min.z() - kHandheldHeight_m;
  const double ceiling_z = std::max(floor_z + rng.uniform(2.7, 3.0), pe.max.z() + 0.5);
  const double yaw = std::atan2(axis.y(), axis.x());
  const auto at = [&](double s, double l) -> Eigen::Vector2d { return mean + s * axis + l * side; };
  const Eigen::Vector2d c = at(0.5 * (s0 + s1), l_mid);
  const double half_len = 0.5 * (s1 - s0);
  const double half_w = 0.5 * width;

  Rect floor_rect;
  floor_rect.center = {c.x(), c.y(), floor_z};
  floor_rect.axis_u = {axis.x(), axis.y(), 0.0};
  floor_rect.axis_v = {side.x(), side.y(), 0.0};
  floor_rect.half_u = half_len;
  floor_rect.half_v = half_w;
  floor_rect.material.reflectivity = rng.uniform_f(0.2, 0.4);
  Rect ceiling_rect = floor_rect;
  ceiling_rect.center.z() = ceiling_z;
  ceiling_rect.material.reflectivity = rng.uniform_f(0.6, 0.85);
  b.scene.add(floor_rect);
  b.scene.add(ceiling_rect);
  constexpr double kWall_m = 0.2;
  const double zb = floor_z - 0.1;
  const double zt = ceiling_z + 0.1;
  const float wall_refl = rng.uniform_f(0.55, 0.8);
  for (const double sgn : {1.0, -1.0}) {
    b.scene.add(make_box(at(0.5 * (s0 + s1), l_mid + sgn * (half_w + 0.5 * kWall_m)), zb, zt, yaw,
                         half_len + kWall_m, 0.5 * kWall_m, wall_refl));
  }
  b.scene.add(make_box(at(s0 - 0.5 * kWall_m, l_mid), zb, zt, yaw, 0.5 * kWall_m, half_w + kWall_m,
                       wall_refl));
  b.scene.add(make_box(at(s1 + 0.5 * kWall_m, l_mid), zb, zt, yaw, 0.5 * kWall_m, half_w + kWall_m,
                       wall_refl));

  // Door frames: two jambs and a lintel protruding from the wall, plus a flush door leaf.
  double s = s0 + rng.uniform(2.0, 10.0);
  while (s < s1 - 1.5) {
    const double sgn = rng.sign();
    const double face = l_mid + sgn * half_w;
    Object door;
    const float frame = rng.uniform_f(0.3, 0.6);
    constexpr double kHalfOpening_m = 0.45;
    constexpr double kDoorTop_m = 2.05;
    for (const double ds : {-1.0, 1.0}) {
      door.boxes.push_back(
          make_box(at(s + ds * (kHalfOpening_m + 0.05), face - sgn * 0.5 * kFrameDepth_m), floor_z,
                   floor_z + kDoorTop_m + 0.1, yaw, 0.05, 0.5 * kFrameDepth_m, frame));
    }
    door.boxes.push_back(make_box(at(s, face - sgn * 0.5 * kFrameDepth_m), floor_z + kDoorTop_m,
                                  floor_z + kDoorTop_m + 0.1, yaw, kHalfOpening_m,
                                  0.5 * kFrameDepth_m, frame));
    door.boxes.push_back(make_box(at(s, face - sgn * 0.005), floor_z, floor_z + kDoorTop_m, yaw,
                                  kHalfOpening_m, 0.005, rng.uniform_f(0.3, 0.5)));
    b.commit(door, false);
    s += rng.uniform(6.0, 20.0);
  }
}

}  // namespace

bool parse_scene_kind(std::string_view name, SceneKind& out) {
  for (const SceneKind k :
       {SceneKind::kStreet, SceneKind::kRoom, SceneKind::kCorridor, SceneKind::kField}) {
    if (name == scene_kind_name(k)) {
      out = k;
      return true;
    }
  }
  return false;
}

std::string_view scene_kind_name(SceneKind kind) {
  switch (kind) {
    case SceneKind::kStreet:
      return "street";
    case SceneKind::kRoom:
      return "room";
    case SceneKind::kCorridor:
      return "corridor";
    case SceneKind::kField:
      return "field";
  }
  return "unknown";
}

Scene generate_scene(const SceneConfig& config, std::span<const Eigen::Vector3d> path_world) {
  const std::vector<Eigen::Vector3d> path = sanitize(path_world);
  const Extent extent = extent_of(path);
  Builder builder(config, path);
  switch (config.kind) {
    case SceneKind::kStreet: {
      Guide guide(path, kGuideExtension_m);
      generate_street(builder, guide, extent);
      break;
    }
    case SceneKind::kField: {
      Guide guide(path, kGuideExtension_m);
      generate_field(builder, guide, extent);
      break;
    }
    case SceneKind::kRoom:
      generate_room(builder, extent);
      break;
    case SceneKind::kCorridor:
      generate_corridor(builder, path, extent);
      break;
  }
  builder.scene.build();
  return std::move(builder.scene);
}

}  // namespace liod::sim
