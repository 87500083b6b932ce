/// @file scene.cpp
/// Exact ray/primitive intersections and the bounding-volume hierarchy of liod::sim::Scene.

#include "liod/sim/scene.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>

namespace liod::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Below this |cos| between a ray and a plane the ray counts as parallel to it.
constexpr double kParallelEps = 1e-12;
/// Padding of primitive bounds so rounding at edges and flat (zero-thickness) bounds never lose
/// a hit that the exact primitive test finds [m].
constexpr double kBoundsPad_m = 1e-7;
/// Leaves hold at most this many primitives (unless all centroids coincide).
constexpr std::uint32_t kMaxLeafSize = 4;
/// Number of centroid bins per axis for the surface-area heuristic.
constexpr int kSahBins = 16;
/// Maximum tree depth; the traversal stack holds one entry per level.
constexpr int kMaxDepth = 60;
constexpr std::size_t kStackSize = 64;
/// A primitive whose bounds span more than this fraction of the scene's largest extent on any
/// axis is tested for every ray instead of being put into the hierarchy.
constexpr double kLargeFraction = 0.25;
/// At most this many primitives are kept outside the hierarchy (the largest ones).
constexpr std::size_t kMaxLarge = 32;

void extend(Aabb& box, const Eigen::Vector3d& p) {
  box.min = box.min.cwiseMin(p);
  box.max = box.max.cwiseMax(p);
}

void extend(Aabb& box, const Aabb& other) {
  box.min = box.min.cwiseMin(other.min);
  box.max = box.max.cwiseMax(other.max);
}

bool is_empty(const Aabb& box) {
  return (box.max.array() < box.min.array()).any();
}

double half_area(const Aabb& box) {
  if (is_empty(box)) return 0.0;
  const Eigen::Vector3d e = box.max - box.min;
  return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
}

Aabb padded(Aabb box) {
  const Eigen::Vector3d pad = Eigen::Vector3d::Constant(kBoundsPad_m) +
                              1e-12 * box.min.cwiseAbs().cwiseMax(box.max.cwiseAbs());
  box.min -= pad;
  box.max += pad;
  return box;
}

Aabb rect_bounds(const Rect& r) {
  const Eigen::Vector3d e = r.axis_u.cwiseAbs() * r.half_u + r.axis_v.cwiseAbs() * r.half_v;
  return padded(Aabb{r.center - e, r.center + e});
}

Aabb box_bounds(const Box& b) {
  const Eigen::Vector3d e = b.T_world_box.linear().cwiseAbs() * b.half_extents;
  const Eigen::Vector3d c = b.T_world_box.translation();
  return padded(Aabb{c - e, c + e});
}

Aabb cylinder_bounds(const Cylinder& c) {
  // A disc of radius r with unit normal a extends r * sqrt(1 - a_i^2) along world axis i.
  const Eigen::Vector3d e =
      c.radius * (Eigen::Vector3d::Ones() - c.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
  const Eigen::Vector3d top = c.base_center + c.height * c.axis;
  Aabb box{c.base_center - e, c.base_center + e};
  extend(box, Aabb{top - e, top + e});
  return padded(box);
}

bool finite(const Eigen::Vector3d& v) {
  return v.allFinite();
}

/// Unit vector along v, or fallback when v is zero or not finite.
Eigen::Vector3d unit_or(const Eigen::Vector3d& v, const Eigen::Vector3d& fallback) {
  const double n = v.norm();
  if (!(n > 1e-300) || !std::isfinite(n)) return fallback;
  return v / n;
}

/// Flips n so that it faces against the ray direction d (towards the ray origin).
Eigen::Vector3d facing(const Eigen::Vector3d& n, const Eigen::Vector3d& d) {
  return n.dot(d) > 0.0 ? Eigen::Vector3d(-n) : n;
}

bool hit_rect(const Rect& r, const Ray& ray, double t_min, double t_max, double& t,
              Eigen::Vector3d& normal) {
  const Eigen::Vector3d n = r.axis_u.cross(r.axis_v);
  const double denom = n.dot(ray.direction);
  if (std::abs(denom) < kParallelEps) return false;
  t = n.dot(r.center - ray.origin) / denom;
  if (!(t > t_min && t < t_max)) return false;
  const Eigen::Vector3d rel = ray.origin + t * ray.direction - r.center;
  if (std::abs(rel.dot(r.axis_u)) > r.half_u || std::abs(rel.dot(r.axis_v)) > r.half_v) {
    return false;
  }
  normal = denom < 0.0 ? n : Eigen::Vector3d(-n);
  return true;
}

/// Slab method in the box frame (Kay & Kajiya, SIGGRAPH 1986). Entering and leaving faces both
/// get the normal -sign(d_axis) e_axis, which faces the ray origin in either case.
bool hit_box(const Box& b, const Ray& ray, double t_min, double t_max, double& t,
             Eigen::Vector3d& normal) {
  const auto R = b.T_world_box.linear();
  const Eigen::Vector3d o = R.transpose() * (ray.origin - b.T_world_box.translation());
  const Eigen::Vector3d d = R.transpose() * ray.direction;
  double t_near = -kInf;
  double t_far = kInf;
  int axis_near = -1;
  int axis_far = -1;
  for (int i = 0; i < 3; ++i) {
    const double h = b.half_extents[i];
    if (std::abs(d[i]) < kParallelEps) {
      if (std::abs(o[i]) > h) return false;
      continue;
    }
    double t0 = (-h - o[i]) / d[i];
    double t1 = (h - o[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      axis_near = i;
    }
    if (t1 < t_far) {
      t_far = t1;
      axis_far = i;
    }
    if (t_near > t_far) return false;
  }
  int axis = -1;
  if (t_near > t_min && t_near < t_max) {
    t = t_near;
    axis = axis_near;
  } else if (t_near <= t_min && t_far > t_min && t_far < t_max) {
    t = t_far;
    axis = axis_far;
  }
  if (axis < 0) return false;
  Eigen::Vector3d n_box = Eigen::Vector3d::Zero();
  n_box[axis] = d[axis] > 0.0 ? -1.0 : 1.0;
  normal = R * n_box;
  return true;
}

/// Capped cylinder: quadratic for the side in the plane orthogonal to the axis, plus two discs.
bool hit_cylinder(const Cylinder& c, const Ray& ray, double t_min, double t_max, double& t,
                  Eigen::Vector3d& normal) {
  const Eigen::Vector3d& a = c.axis;
  const Eigen::Vector3d w = ray.origin - c.base_center;
  const double wa = w.dot(a);
  const double da = ray.direction.dot(a);
  const Eigen::Vector3d wp = w - wa * a;
  const Eigen::Vector3d dp = ray.direction - da * a;
  const double r2 = c.radius * c.radius;
  bool found = false;
  double best = t_max;

  const double qa = dp.squaredNorm();
  if (qa > 1e-18) {
    const double qb = wp.dot(dp);  // half of the linear coefficient
    const double qc = wp.squaredNorm() - r2;
    const double disc = qb * qb - qa * qc;
    if (disc >= 0.0) {
      // Numerically stable roots (Press et al., Numerical Recipes, sec. 5.6).
      const double q = -(qb + std::copysign(std::sqrt(disc), qb));
      std::array<double, 2> roots{q / qa, q != 0.0 ? qc / q : q / qa};
      if (roots[0] > roots[1]) std::swap(roots[0], roots[1]);
      for (const double tr : roots) {
        if (!(tr > t_min && tr < best)) continue;
        const double s = wa + tr * da;
        if (s < 0.0 || s > c.height) continue;
        best = tr;
        normal = facing(unit_or(wp + tr * dp, Eigen::Vector3d::UnitX()), ray.direction);
        found = true;
        break;
      }
    }
  }
  if (std::abs(da) > kParallelEps) {
    for (const double s_cap : {0.0, c.height}) {
      const double tc = (s_cap - wa) / da;
      if (!(tc > t_min && tc < best)) continue;
      if ((wp + tc * dp).squaredNorm() > r2) continue;
      best = tc;
      normal = da > 0.0 ? Eigen::Vector3d(-a) : a;
      found = true;
    }
  }
  if (found) t = best;
  return found;
}

/// Ray data precomputed for the slab tests against node bounds.
struct RayBoxTester {
  std::array<double, 3> origin{};
  std::array<double, 3> inv_dir{};

  explicit RayBoxTester(const Ray& ray) {
    for (int i = 0; i < 3; ++i) {
      const double d = ray.direction[i];
      origin[static_cast<std::size_t>(i)] = ray.origin[i];
      // A huge finite inverse keeps 0 * inv finite when the origin lies on a slab plane.
      inv_dir[static_cast<std::size_t>(i)] = std::abs(d) < 1e-30 ? std::copysign(1e30, d) : 1.0 / d;
    }
  }

  /// Entry distance into box when the ray overlaps it within (t_min, t_max), else +inf.
  double entry(const Aabb& box, double t_min, double t_max) const {
    double t_near = t_min;
    double t_far = t_max;
    for (std::size_t i = 0; i < 3; ++i) {
      const auto k = static_cast<Eigen::Index>(i);
      const double t0 = (box.min[k] - origin[i]) * inv_dir[i];
      const double t1 = (box.max[k] - origin[i]) * inv_dir[i];
      t_near = std::max(t_near, std::min(t0, t1));
      t_far = std::min(t_far, std::max(t0, t1));
    }
    return t_near <= t_far ? t_near : kInf;
  }
};

/// The next double above x (x finite), without a libm call for the common positive case.
double next_up(double x) {
  if (x > 0.0 && x < std::numeric_limits<double>::max()) {
    return std::bit_cast<double>(std::bit_cast<std::uint64_t>(x) + 1U);
  }
  return std::nextafter(x, kInf);
}

}  // namespace

std::uint32_t Scene::add_ref(PrimKind kind, std::size_t index) {
  const auto id = static_cast<std::uint32_t>(prims_.size());
  prims_.push_back(PrimRef{kind, static_cast<std::uint32_t>(index)});
  built_ = false;
  return id;
}

std::uint32_t Scene::add(const Rect& r) {
  Rect s = r;
  s.axis_u = unit_or(r.axis_u, Eigen::Vector3d::UnitX());
  const Eigen::Vector3d v = r.axis_v - r.axis_v.dot(s.axis_u) * s.axis_u;
  s.axis_v = unit_or(v, s.axis_u.unitOrthogonal());
  s.half_u = std::abs(r.half_u);
  s.half_v = std::abs(r.half_v);
  rects_.push_back(s);
  prim_bounds_.push_back(rect_bounds(s));
  return add_ref(PrimKind::kRect, rects_.size() - 1);
}

std::uint32_t Scene::add(const Box& b) {
  Box s = b;
  // Re-orthonormalise the rotation (a slightly non-orthogonal input would break the slab test).
  const Eigen::Quaterniond q(b.T_world_box.linear());
  s.T_world_box.linear() = q.coeffs().allFinite() && q.norm() > 1e-300
                               ? q.normalized().toRotationMatrix()
                               : Eigen::Matrix3d::Identity();
  s.half_extents = b.half_extents.cwiseAbs();
  boxes_.push_back(s);
  prim_bounds_.push_back(box_bounds(s));
  return add_ref(PrimKind::kBox, boxes_.size() - 1);
}

std::uint32_t Scene::add(const Cylinder& c) {
  Cylinder s = c;
  s.axis = unit_or(c.axis, Eigen::Vector3d::UnitZ());
  s.radius = std::abs(c.radius);
  if (c.height < 0.0) {  // a negative height means the same cylinder grown the other way
    s.base_center = c.base_center + c.height * s.axis;
    s.height = -c.height;
  }
  cylinders_.push_back(s);
  prim_bounds_.push_back(cylinder_bounds(s));
  return add_ref(PrimKind::kCylinder, cylinders_.size() - 1);
}

std::size_t Scene::size() const {
  return prims_.size();
}

Aabb Scene::bounds() const {
  Aabb box;
  for (const Aabb& b : prim_bounds_) extend(box, b);
  return box;
}

void Scene::build() {
  nodes_.clear();
  order_.clear();
  large_.clear();
  const Aabb all = bounds();
  std::vector<std::uint32_t> candidates;
  if (!is_empty(all)) {
    const double scene_extent = (all.max - all.min).maxCoeff();
    for (std::uint32_t id = 0; id < prims_.size(); ++id) {
      const Aabb& b = prim_bounds_[id];
      if ((b.max - b.min).maxCoeff() > kLargeFraction * scene_extent) candidates.push_back(id);
    }
    // Keep only the largest ones out of the hierarchy, by half surface area (ties: lower id).
    std::stable_sort(candidates.begin(), candidates.end(), [&](std::uint32_t a, std::uint32_t b) {
      return half_area(prim_bounds_[a]) > half_area(prim_bounds_[b]);
    });
    if (candidates.size() > kMaxLarge) candidates.resize(kMaxLarge);
    std::sort(candidates.begin(), candidates.end());
  }
  large_ = candidates;
  std::vector<bool> is_large(prims_.size(), false);
  for (const std::uint32_t id : large_) is_large[id] = true;
  for (std::uint32_t id = 0; id < prims_.size(); ++id) {
    if (!is_large[id]) order_.push_back(id);
  }
  std::vector<Eigen::Vector3d> centroids(prims_.size());
  for (std::uint32_t id = 0; id < prims_.size(); ++id) {
    centroids[id] = 0.5 * (prim_bounds_[id].min + prim_bounds_[id].max);
  }
  if (!order_.empty()) {
    nodes_.reserve(2 * order_.size());
    build_node(0, static_cast<std::uint32_t>(order_.size()), 0, centroids);
  }
  built_ = true;
}

std::uint32_t Scene::build_node(std::uint32_t first, std::uint32_t count, int depth,
                                std::vector<Eigen::Vector3d>& centroids) {
  const auto node_index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Aabb box;
  Aabb centroid_box;
  for (std::uint32_t i = first; i < first + count; ++i) {
    extend(box, prim_bounds_[order_[i]]);
    extend(centroid_box, centroids[order_[i]]);
  }
  nodes_[node_index].box = box;
  const auto make_leaf = [&] {
    nodes_[node_index].left_or_first = first;
    nodes_[node_index].count = count;
    return node_index;
  };
  if (count <= 1 || depth >= kMaxDepth) return make_leaf();

  const Eigen::Vector3d c_extent = centroid_box.max - centroid_box.min;
  int axis = 0;
  c_extent.maxCoeff(&axis);
  std::uint32_t mid = first + count / 2;
  const auto begin = order_.begin() + first;
  const auto end = begin + count;

  if (c_extent[axis] <= 0.0) {
    // All centroids coincide: no spatial split helps; split by index if the leaf is too big.
    if (count <= kMaxLeafSize) return make_leaf();
  } else {
    // Binned SAH over the axis of largest centroid extent (Wald 2007, sec. 3).
    struct Bin {
      Aabb box;
      std::uint32_t count = 0;
    };
    std::array<Bin, kSahBins> bins{};
    const double scale = kSahBins / c_extent[axis];
    const auto bin_of = [&](std::uint32_t id) {
      const int b = static_cast<int>((centroids[id][axis] - centroid_box.min[axis]) * scale);
      return std::clamp(b, 0, kSahBins - 1);
    };
    for (std::uint32_t i = first; i < first + count; ++i) {
      Bin& bin = bins[static_cast<std::size_t>(bin_of(order_[i]))];
      extend(bin.box, prim_bounds_[order_[i]]);
      ++bin.count;
    }
    std::array<double, kSahBins - 1> cost_left{};
    std::array<std::uint32_t, kSahBins - 1> n_left{};
    Aabb acc;
    std::uint32_t n = 0;
    for (int i = 0; i < kSahBins - 1; ++i) {
      extend(acc, bins[static_cast<std::size_t>(i)].box);
      n += bins[static_cast<std::size_t>(i)].count;
      n_left[static_cast<std::size_t>(i)] = n;
      cost_left[static_cast<std::size_t>(i)] = half_area(acc) * n;
    }
    acc = Aabb{};
    n = 0;
    double best_cost = kInf;
    int best_split = -1;
    for (int i = kSahBins - 1; i > 0; --i) {
      extend(acc, bins[static_cast<std::size_t>(i)].box);
      n += bins[static_cast<std::size_t>(i)].count;
      const auto li = static_cast<std::size_t>(i - 1);
      if (n_left[li] == 0 || n == 0) continue;
      const double cost = cost_left[li] + half_area(acc) * n;
      if (cost < best_cost) {
        best_cost = cost;
        best_split = i;
      }
    }
    // Cost model: traversal step 1, primitive test 1, relative to the parent's area.
    const double parent_area = half_area(box);
    const double split_cost = 1.0 + (parent_area > 0.0 ? best_cost / parent_area : kInf);
    if (best_split < 0 || (split_cost >= static_cast<double>(count) && count <= kMaxLeafSize)) {
      if (count <= kMaxLeafSize) return make_leaf();
      // Fall through to a median split when binning could not separate a big node.
      std::nth_element(begin, begin + count / 2, end, [&](std::uint32_t a, std::uint32_t b) {
        return centroids[a][axis] < centroids[b][axis];
      });
    } else {
      const auto it = std::stable_partition(
          begin, end, [&](std::uint32_t id) { return bin_of(id) < best_split; });
      mid = static_cast<std::uint32_t>(it - order_.begin());
    }
  }
  if (mid == first || mid == first + count) mid = first + count / 2;
  const std::uint32_t left = build_node(first, mid - first, depth + 1, centroids);
  const std::uint32_t right = build_node(mid, first + count - mid, depth + 1, centroids);
  nodes_[node_index].left_or_first = left;
  nodes_[node_index].right = right;
  nodes_[node_index].count = 0;
  return node_index;
}

bool Scene::intersect_primitive(std::uint32_t id, const Ray& ray, double t_min, double t_max,
                                Hit& hit) const {
  const PrimRef ref = prims_[id];
  double t = 0.0;
  Eigen::Vector3d normal;
  bool ok = false;
  float reflectivity = 0.0F;
  switch (ref.kind) {
    case PrimKind::kRect: {
      const Rect& r = rects_[ref.index];
      ok = hit_rect(r, ray, t_min, t_max, t, normal);
      reflectivity = r.material.reflectivity;
      break;
    }
    case PrimKind::kBox: {
      const Box& b = boxes_[ref.index];
      ok = hit_box(b, ray, t_min, t_max, t, normal);
      reflectivity = b.material.reflectivity;
      break;
    }
    case PrimKind::kCylinder: {
      const Cylinder& c = cylinders_[ref.index];
      ok = hit_cylinder(c, ray, t_min, t_max, t, normal);
      reflectivity = c.material.reflectivity;
      break;
    }
  }
  if (!ok) return false;
  hit.distance = t;
  hit.normal = normal;
  hit.reflectivity = reflectivity;
  hit.primitive_id = id;
  return true;
}

bool Scene::intersect_one(std::uint32_t id, const Ray& ray, double t_min, double t_max,
                          Hit& hit) const {
  if (id >= prims_.size() || !finite(ray.origin) || !finite(ray.direction)) return false;
  return intersect_primitive(id, ray, t_min, t_max, hit);
}

namespace {

/// A single primitive's hit with its material, through the matching exact test.
template <typename Primitive, typename Test>
bool hit_one(const Primitive& p, const Ray& ray, double t_min, double t_max, Hit& hit, Test test) {
  double t = 0.0;
  Eigen::Vector3d normal;
  if (!test(p, ray, t_min, t_max, t, normal)) return false;
  hit.distance = t;
  hit.normal = normal;
  hit.reflectivity = p.material.reflectivity;
  return true;
}

}  // namespace

bool intersect_primitive(const Box& box, const Ray& ray, double t_min, double t_max, Hit& hit) {
  return hit_one(box, ray, t_min, t_max, hit, hit_box);
}

bool intersect_primitive(const Cylinder& cylinder, const Ray& ray, double t_min, double t_max,
                         Hit& hit) {
  return hit_one(cylinder, ray, t_min, t_max, hit, hit_cylinder);
}

void Scene::test_primitive(std::uint32_t id, const Ray& ray, double t_min, double& best_t,
                           bool& found, Hit& best) const {
  // Accept a hit at exactly best_t too, so that ties resolve to the lower id in any order.
  const double upper = found ? next_up(best_t) : best_t;
  Hit h;
  if (!intersect_primitive(id, ray, t_min, upper, h)) return;
  if (found && (h.distance > best_t || (h.distance == best_t && id > best.primitive_id))) return;
  best = h;
  best_t = h.distance;
  found = true;
}

bool Scene::intersect_brute_force(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  if (!finite(ray.origin) || !finite(ray.direction) || !(t_min < t_max)) return false;
  double best_t = t_max;
  bool found = false;
  for (std::uint32_t id = 0; id < prims_.size(); ++id) {
    test_primitive(id, ray, t_min, best_t, found, hit);
  }
  return found;
}

bool Scene::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  if (!built_) return intersect_brute_force(ray, t_min, t_max, hit);
  if (!finite(ray.origin) || !finite(ray.direction) || !(t_min < t_max)) return false;
  double best_t = t_max;
  bool found = false;
  for (const std::uint32_t id : large_) test_primitive(id, ray, t_min, best_t, found, hit);
  if (nodes_.empty()) return found;

  const RayBoxTester tester(ray);
  struct Entry {
    std::uint32_t node;
    double t;
  };
  std::array<Entry, kStackSize> stack;  // not zeroed: entries are written before being read
  std::size_t sp = 0;
  double t_root = tester.entry(nodes_[0].box, t_min, best_t);
  if (t_root == kInf) return found;
  std::uint32_t current = 0;
  while (true) {
    const Node& node = nodes_[current];
    bool descend = false;
    if (node.count > 0) {
      for (std::uint32_t i = node.left_or_first; i < node.left_or_first + node.count; ++i) {
        test_primitive(order_[i], ray, t_min, best_t, found, hit);
      }
    } else {
      const double t_left = tester.entry(nodes_[node.left_or_first].box, t_min, best_t);
      const double t_right = tester.entry(nodes_[node.right].box, t_min, best_t);
      const bool hit_left = t_left != kInf;
      const bool hit_right = t_right != kInf;
      if (hit_left && hit_right) {
        const bool left_first = t_left <= t_right;
        current = left_first ? node.left_or_first : node.right;
        stack[sp++] = left_first ? Entry{node.right, t_right} : Entry{node.left_or_first, t_left};
        descend = true;
      } else if (hit_left || hit_right) {
        current = hit_left ? node.left_or_first : node.right;
        descend = true;
      }
    }
    if (descend) continue;
    // Pop the next subtree that may still hold something nearer than the best hit.
    bool popped = false;
    while (sp > 0) {
      const Entry e = stack[--sp];
      if (e.t <= best_t) {
        current = e.node;
        popped = true;
        break;
      }
    }
    if (!popped) break;
  }
  return found;
}

}  // namespace liod::sim
