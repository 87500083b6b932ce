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
#include "scene_builder.hpp"

namespace liod::sim {
namespace detail {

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
    b.effects.rough_ground.ground_ids.push_back(b.scene.add(
        horizontal_rect({c.x(), c.y(), flat_z}, half.x(), half.y(), kAsphaltReflectivity)));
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
    b.effects.rough_ground.ground_ids.push_back(b.scene.add(r));
  }
  constexpr double kBaseDrop_m = 0.3;
  b.effects.rough_ground.ground_ids.push_back(b.scene.add(horizontal_rect(
      {c.x(), c.y(), min_ground - kBaseDrop_m}, half.x(), half.y(), kAsphaltReflectivity)));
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
  // With foliage on, the crown is a volume (random depth per ray) instead of a solid.
  const bool volume = b.foliage_on();
  tree.foliage = {FoliageKind::kCanopy, kCanopyExtinction_per_m, foliage};
  if (rng.chance(0.5)) {
    const double r = rng.uniform(1.2, 2.5);
    Cylinder crown = make_post(xy, crown_bottom, crown_h, r, foliage);
    (volume ? tree.foliage_cylinders : tree.cylinders).push_back(crown);
  } else {
    (volume ? tree.foliage_boxes : tree.boxes)
        .push_back(make_box(xy, crown_bottom, crown_bottom + crown_h,
                            rng.uniform(0.0, std::numbers::pi), rng.uniform(1.0, 2.0),
                            rng.uniform(1.0, 2.0), foliage));
  }
  b.commit(tree);
}

}  // namespace detail

namespace {

using namespace detail;  // NOLINT(google-build-using-namespace): the generators' own toolkit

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
        if (placed && b.world.facade_relief) {
          add_facade_relief(b, g, side, offset, length, height, facade);
        }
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

/// Field: open ground with rocks, trees and fence segments 80-200 m apart on each side: nearly
/// featureless (the flat ground constrains height, roll and pitch only).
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
      s += rng.uniform(80.0, 200.0);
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
  for (const SceneKind k : {SceneKind::kStreet, SceneKind::kRoom, SceneKind::kCorridor,
                            SceneKind::kField, SceneKind::kTunnel, SceneKind::kHighway}) {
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
    case SceneKind::kTunnel:
      return "tunnel";
    case SceneKind::kHighway:
      return "highway";
  }
  return "unknown";
}

GeneratedWorld generate_world(const SceneConfig& config, const WorldConfig& world,
                              std::span<const Eigen::Vector3d> path_world,
                              std::span<const StampNs> path_times) {
  std::vector<Eigen::Vector3d> path;
  std::vector<StampNs> times;
  for (std::size_t i = 0; i < path_world.size(); ++i) {
    if (!path_world[i].allFinite()) continue;
    path.push_back(path_world[i]);
    if (path_times.size() == path_world.size()) times.push_back(path_times[i]);
  }
  if (path.empty()) path = sanitize(path_world);
  const Extent extent = extent_of(path);
  Builder builder(config, path, world);
  GeneratedWorld out;
  const bool along_guide = config.kind != SceneKind::kRoom && config.kind != SceneKind::kCorridor;
  if (along_guide) {
    const double extension_m =
        config.kind == SceneKind::kTunnel ? kTunnelGuideExtension_m : kGuideExtension_m;
    Guide guide(path, extension_m);
    using Generator = void (*)(Builder&, Guide&, const Extent&);
    const Generator generate = config.kind == SceneKind::kStreet   ? generate_street
                               : config.kind == SceneKind::kField  ? generate_field
                               : config.kind == SceneKind::kTunnel ? generate_tunnel
                                                                   : generate_highway;
    generate(builder, guide, extent);
    out.guide = guide.lanes();
    out.path_start_s_m = std::ceil(extension_m / kGuideStep_m) * kGuideStep_m;
    add_world_effects(builder, config.kind, out.guide, out.path_start_s_m, path, times);
  } else {
    if (config.kind == SceneKind::kRoom) {
      generate_room(builder, extent);
    } else {
      generate_corridor(builder, path, extent);
    }
    add_world_effects(builder, config.kind, nullptr, 0.0, path, times);
  }
  builder.scene.build();
  builder.effects.foliage.build();
  std::sort(builder.effects.rough_ground.ground_ids.begin(),
            builder.effects.rough_ground.ground_ids.end());
  out.scene = std::move(builder.scene);
  out.effects = std::move(builder.effects);
  out.features = std::move(builder.features);
  return out;
}

Scene generate_scene(const SceneConfig& config, std::span<const Eigen::Vector3d> path_world) {
  return generate_world(config, WorldConfig{}, path_world).scene;
}

}  // namespace liod::sim
