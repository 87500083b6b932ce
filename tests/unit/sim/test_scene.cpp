/// @file test_scene.cpp
/// Ray/primitive intersections against analytic results, the hierarchy against brute force, and
/// the generated scenes against their contracts (clearance, enclosure, determinism).

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <numbers>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "liod/sim/scene.hpp"

namespace liod::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kEps = 1e-9;
constexpr double kInf = std::numeric_limits<double>::infinity();

Ray make_ray(const Vector3d& origin, const Vector3d& direction) {
  return Ray{origin, direction.normalized()};
}

/// Scene of one primitive, built.
template <typename P>
Scene single(const P& p) {
  Scene s;
  s.add(p);
  s.build();
  return s;
}

// ---------------------------------------------------------------- Rect

TEST(SceneRect, HitsInsideExtentsWithNormalFacingOrigin) {
  Rect r;
  r.center = {1.0, 2.0, 0.0};
  r.half_u = 2.0;
  r.half_v = 1.0;
  r.material.reflectivity = 0.25F;
  const Scene s = single(r);
  Hit h;
  ASSERT_TRUE(s.intersect(make_ray({1.5, 2.5, 5.0}, {0, 0, -1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 5.0, kEps);
  EXPECT_NEAR((h.normal - Vector3d::UnitZ()).norm(), 0.0, kEps);
  EXPECT_FLOAT_EQ(h.reflectivity, 0.25F);
  EXPECT_EQ(h.primitive_id, 0U);
  ASSERT_TRUE(s.intersect(make_ray({1.5, 2.5, -3.0}, {0, 0, 1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 3.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitZ()).norm(), 0.0, kEps);
  // Oblique: from (1, 2, 4) towards (3, 2.5, 0) (inside, |u| = 2 is the edge).
  const Vector3d target(2.9, 2.5, 0.0);
  const Vector3d o(1.0, 2.0, 4.0);
  ASSERT_TRUE(s.intersect(make_ray(o, target - o), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, (target - o).norm(), kEps);
}

TEST(SceneRect, MissesOutsideExtentsParallelAndOutsideWindow) {
  Rect r;
  r.half_u = 2.0;
  r.half_v = 1.0;
  const Scene s = single(r);
  Hit h;
  EXPECT_FALSE(s.intersect(make_ray({2.01, 0.0, 1.0}, {0, 0, -1}), 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(make_ray({0.0, 1.01, 1.0}, {0, 0, -1}), 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(make_ray({0.0, 0.0, 1.0}, {1, 0, 0}), 0.0, kInf, h));  // parallel
  EXPECT_FALSE(s.intersect(make_ray({0.0, 0.0, 0.0}, {1, 0, 0}), 0.0, kInf, h));  // in plane
  EXPECT_FALSE(s.intersect(make_ray({0.0, 0.0, 1.0}, {0, 0, 1}), 0.0, kInf, h));  // away
  EXPECT_FALSE(s.intersect(make_ray({0.0, 0.0, 1.0}, {0, 0, -1}), 0.0, 1.0, h));  // t_max open
  EXPECT_TRUE(s.intersect(make_ray({0.0, 0.0, 1.0}, {0, 0, -1}), 0.0, 1.0 + 1e-9, h));
  EXPECT_FALSE(s.intersect(make_ray({0.0, 0.0, 1.0}, {0, 0, -1}), 1.0, 5.0, h));  // t_min open
  EXPECT_TRUE(s.intersect(make_ray({0.0, 0.0, 1.0}, {0, 0, -1}), 1.0 - 1e-9, 5.0, h));
}

TEST(SceneRect, RotatedRect) {
  // A rect in the plane x = 3, spanning y in [-1, 1] and z in [0, 4].
  Rect r;
  r.center = {3.0, 0.0, 2.0};
  r.axis_u = Vector3d::UnitY();
  r.axis_v = Vector3d::UnitZ();
  r.half_u = 1.0;
  r.half_v = 2.0;
  const Scene s = single(r);
  Hit h;
  ASSERT_TRUE(s.intersect(make_ray({0.0, 0.5, 3.5}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 3.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitX()).norm(), 0.0, kEps);
  EXPECT_FALSE(s.intersect(make_ray({0.0, 0.5, 4.5}, {1, 0, 0}), 0.0, kInf, h));
  ASSERT_TRUE(s.intersect(make_ray({6.0, -0.5, 0.5}, {-1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR((h.normal - Vector3d::UnitX()).norm(), 0.0, kEps);
}

// ---------------------------------------------------------------- Box

TEST(SceneBox, AxisAlignedFromOutsideAndInside) {
  Box b;
  b.half_extents = {1.0, 2.0, 3.0};
  const Scene s = single(b);
  Hit h;
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.5, 0.5}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 4.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitX()).norm(), 0.0, kEps);
  ASSERT_TRUE(s.intersect(make_ray({0.2, 0.0, 10.0}, {0, 0, -1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 7.0, kEps);
  EXPECT_NEAR((h.normal - Vector3d::UnitZ()).norm(), 0.0, kEps);
  // From inside: the exit face, normal pointing back towards the origin.
  ASSERT_TRUE(s.intersect(make_ray({0.0, 0.0, 0.0}, {0, 1, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 2.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitY()).norm(), 0.0, kEps);
  // t_min beyond the entry face: the far face is hit.
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.0, 0.0}, {1, 0, 0}), 4.5, kInf, h));
  EXPECT_NEAR(h.distance, 6.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitX()).norm(), 0.0, kEps);
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 0.0, 0.0}, {1, 0, 0}), 0.0, 4.0, h));
  // Misses: beside, parallel outside a slab, pointing away.
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 2.01, 0.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 0.0, 3.5}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 0.0, 0.0}, {-1, 0, 0}), 0.0, kInf, h));
  // Grazing along a face plane (inside the closed slab) still hits the box edge-on.
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 2.0, 0.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 4.0, kEps);
}

TEST(SceneBox, YawedBoxHitsTheAnalyticFace) {
  // Unit cube rotated 45 deg about z; the ray y = 0.3 along +x enters through the box's +y face
  // (x' = (x + y)/sqrt2, y' = (y - x)/sqrt2 hits y' = 1 last), at x = 0.3 - sqrt2.
  Box b;
  b.T_world_box = Eigen::AngleAxisd(std::numbers::pi / 4.0, Vector3d::UnitZ());
  const Scene s = single(b);
  Hit h;
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.3, 0.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 5.0 + 0.3 - std::sqrt(2.0), kEps);
  const Vector3d expected = Vector3d(-1.0, 1.0, 0.0).normalized();
  EXPECT_NEAR((h.normal - expected).norm(), 0.0, kEps);
}

TEST(SceneBox, ArbitraryPoseEqualsTheBoxFrameResult) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    Box b;
    const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    b.T_world_box = Eigen::Translation3d(u(rng) * 10, u(rng) * 10, u(rng) * 10) * q;
    b.half_extents = {1.0 + std::abs(u(rng)), 0.5, 2.0};
    const Scene s = single(b);
    // In the box frame: from (-5, y, z) along +x enters the -x face at t = 5 - hx.
    const Vector3d o_box(-5.0, 0.4 * u(rng), 1.5 * u(rng));
    const Ray ray{b.T_world_box * o_box, b.T_world_box.linear() * Vector3d::UnitX()};
    Hit h;
    ASSERT_TRUE(s.intersect(ray, 0.0, kInf, h));
    EXPECT_NEAR(h.distance, 5.0 - b.half_extents.x(), 1e-9);
    EXPECT_NEAR((h.normal + ray.direction).norm(), 0.0, 1e-9);
  }
}

// ---------------------------------------------------------------- Cylinder

TEST(SceneCylinder, SideAndCapsFromOutsideAndInside) {
  Cylinder c;
  c.radius = 1.0;
  c.height = 2.0;
  const Scene s = single(c);
  Hit h;
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.0, 1.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 4.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitX()).norm(), 0.0, kEps);
  // Off-centre side hit: x = -sqrt(1 - 0.6^2) = -0.8.
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.6, 1.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 4.2, kEps);
  EXPECT_NEAR((h.normal - Vector3d(-0.8, 0.6, 0.0)).norm(), 0.0, kEps);
  // From inside: side and caps, normals facing the origin.
  ASSERT_TRUE(s.intersect(make_ray({0.0, 0.0, 1.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 1.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitX()).norm(), 0.0, kEps);
  ASSERT_TRUE(s.intersect(make_ray({0.0, 0.0, 1.5}, {0, 0, 1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 0.5, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitZ()).norm(), 0.0, kEps);
  ASSERT_TRUE(s.intersect(make_ray({0.3, 0.0, 1.5}, {0, 0, -1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 1.5, kEps);
  EXPECT_NEAR((h.normal - Vector3d::UnitZ()).norm(), 0.0, kEps);
  // Caps from outside, straight and oblique (enters the top at t = 1.25, x = 0.75 < r).
  ASSERT_TRUE(s.intersect(make_ray({0.5, 0.0, 10.0}, {0, 0, -1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 8.0, kEps);
  EXPECT_NEAR((h.normal - Vector3d::UnitZ()).norm(), 0.0, kEps);
  ASSERT_TRUE(s.intersect(make_ray({0.0, 0.0, 3.0}, {0.6, 0.0, -0.8}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 1.25, kEps);
  EXPECT_NEAR((h.normal - Vector3d::UnitZ()).norm(), 0.0, kEps);
  ASSERT_TRUE(s.intersect(make_ray({0.2, 0.1, -4.0}, {0, 0, 1}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 4.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitZ()).norm(), 0.0, kEps);
}

TEST(SceneCylinder, GrazingParallelAndMisses) {
  Cylinder c;
  c.radius = 1.0;
  c.height = 2.0;
  const Scene s = single(c);
  Hit h;
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 1.0, 1.0}, {1, 0, 0}), 0.0, kInf, h));  // tangent
  EXPECT_NEAR(h.distance, 5.0, 1e-6);
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 1.0001, 1.0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 0.0, 2.5}, {1, 0, 0}), 0.0, kInf, h));   // above
  EXPECT_FALSE(s.intersect(make_ray({1.5, 0.0, 10.0}, {0, 0, -1}), 0.0, kInf, h));  // beside
  EXPECT_FALSE(s.intersect(make_ray({-5.0, 0.0, 1.0}, {1, 0, 0}), 0.0, 4.0, h));
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.0, 1.0}, {1, 0, 0}), 4.5, kInf, h));  // far side
  EXPECT_NEAR(h.distance, 6.0, kEps);
  EXPECT_NEAR((h.normal + Vector3d::UnitX()).norm(), 0.0, kEps);
}

TEST(SceneCylinder, ArbitraryAxisEqualsTheLocalFrameResult) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    const Eigen::Matrix3d R = q.toRotationMatrix();  // local z is the axis
    Cylinder c;
    c.base_center = Vector3d(u(rng), u(rng), u(rng)) * 20.0;
    c.axis = R.col(2);
    c.radius = 0.5 + std::abs(u(rng));
    c.height = 3.0;
    const Scene s = single(c);
    // Local side ray from (-10, 0, 1) along +x hits at t = 10 - r, normal -x.
    Hit h;
    const Ray side{c.base_center + R * Vector3d(-10.0, 0.0, 1.0), R.col(0)};
    ASSERT_TRUE(s.intersect(side, 0.0, kInf, h));
    EXPECT_NEAR(h.distance, 10.0 - c.radius, 1e-9);
    EXPECT_NEAR((h.normal + R.col(0)).norm(), 0.0, 1e-9);
    // Local cap ray from (0.3 r, 0, 8) along -z hits the top cap at t = 5, normal +axis.
    const Ray cap{c.base_center + R * Vector3d(0.3 * c.radius, 0.0, 8.0), -R.col(2)};
    ASSERT_TRUE(s.intersect(cap, 0.0, kInf, h));
    EXPECT_NEAR(h.distance, 5.0, 1e-9);
    EXPECT_NEAR((h.normal - R.col(2)).norm(), 0.0, 1e-9);
  }
}

// ---------------------------------------------------------------- Scene

TEST(Scene, NearestHitWinsAndIdsFollowAddOrder) {
  Scene s;
  Box far_box;
  far_box.T_world_box.translation() = Vector3d(10.0, 0.0, 0.0);
  Cylinder near_cyl;
  near_cyl.base_center = {5.0, 0.0, -1.0};
  near_cyl.radius = 0.5;
  near_cyl.height = 2.0;
  Rect wall;
  wall.center = {20.0, 0.0, 0.0};
  wall.axis_u = Vector3d::UnitY();
  wall.axis_v = Vector3d::UnitZ();
  EXPECT_EQ(s.add(far_box), 0U);
  EXPECT_EQ(s.add(near_cyl), 1U);
  EXPECT_EQ(s.add(wall), 2U);
  EXPECT_EQ(s.size(), 3U);
  s.build();
  Hit h;
  const Ray ray = make_ray({0, 0, 0}, {1, 0, 0});
  ASSERT_TRUE(s.intersect(ray, 0.0, kInf, h));
  EXPECT_EQ(h.primitive_id, 1U);
  EXPECT_NEAR(h.distance, 4.5, kEps);
  ASSERT_TRUE(s.intersect(ray, 6.0, kInf, h));
  EXPECT_EQ(h.primitive_id, 0U);
  EXPECT_NEAR(h.distance, 9.0, kEps);
  ASSERT_TRUE(s.intersect(ray, 12.0, kInf, h));
  EXPECT_EQ(h.primitive_id, 2U);
  EXPECT_FALSE(s.intersect(ray, 0.0, 4.0, h));
  const Aabb b = s.bounds();
  EXPECT_NEAR(b.min.x(), 4.5, 1e-6);
  EXPECT_NEAR(b.max.x(), 20.0, 1e-6);
  EXPECT_NEAR(b.min.z(), -1.0, 1e-6);
}

TEST(Scene, EmptyUnbuiltAndInvalidInputs) {
  Scene empty;
  empty.build();
  Hit h;
  EXPECT_FALSE(empty.intersect(make_ray({0, 0, 0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_GT(empty.bounds().min.x(), empty.bounds().max.x());

  Scene s;
  Box b;
  b.T_world_box.translation() = Vector3d(3.0, 0.0, 0.0);
  s.add(b);
  // Without build() the result is the same (brute force).
  ASSERT_TRUE(s.intersect(make_ray({0, 0, 0}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 2.0, kEps);
  s.build();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(s.intersect(Ray{{nan, 0, 0}, {1, 0, 0}}, 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(Ray{{0, 0, 0}, {nan, 0, 0}}, 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(Ray{{0, 0, 0}, {0, 0, 0}}, 0.0, kInf, h));
  EXPECT_FALSE(s.intersect(make_ray({0, 0, 0}, {1, 0, 0}), 5.0, 1.0, h));
  // Sanitised inputs: a zero cylinder axis and a negative radius do not break anything.
  Cylinder bad;
  bad.axis = Vector3d::Zero();
  bad.radius = -0.5;
  s.add(bad);
  s.build();
  ASSERT_TRUE(s.intersect(make_ray({-5.0, 0.0, 0.5}, {1, 0, 0}), 0.0, kInf, h));
  EXPECT_NEAR(h.distance, 4.5, kEps);
}

// ---------------------------------------------------------------- synthetic paths

/// A KITTI-like drive at 1.8 m height: straights joined by 90-degree turns of radius 15 m,
/// sampled every step_m, total_m long.
std::vector<Vector3d> drive_path(double total_m, double step_m = 0.5, double height_m = 1.8) {
  const std::vector<double> straights{420.0, 260.0, 530.0, 180.0, 350.0, 610.0, 240.0, 300.0};
  const std::vector<double> turns{1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0, 1.0};
  constexpr double kTurnRadius_m = 15.0;
  std::vector<Vector3d> out;
  Vector2d p(0.0, 0.0);
  double heading = 0.3;
  double s = 0.0;
  std::size_t seg = 0;
  while (s < total_m) {
    const double straight = straights[seg % straights.size()];
    for (double a = 0.0; a < straight && s < total_m; a += step_m, s += step_m) {
      out.emplace_back(p.x(), p.y(), height_m);
      p += step_m * Vector2d(std::cos(heading), std::sin(heading));
    }
    const double turn = turns[seg % turns.size()];
    const double arc = 0.5 * std::numbers::pi * kTurnRadius_m;
    for (double a = 0.0; a < arc && s < total_m; a += step_m, s += step_m) {
      out.emplace_back(p.x(), p.y(), height_m);
      heading += turn * step_m / kTurnRadius_m;
      p += step_m * Vector2d(std::cos(heading), std::sin(heading));
    }
    ++seg;
  }
  return out;
}

/// Handheld loop inside a room: an ellipse with some height wobble.
std::vector<Vector3d> room_path() {
  std::vector<Vector3d> out;
  for (int i = 0; i < 400; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 400.0;
    out.emplace_back(4.0 + 2.0 * std::cos(a), -1.0 + 1.2 * std::sin(a),
                     1.4 + 0.1 * std::sin(3 * a));
  }
  return out;
}

/// Walk along a diagonal corridor with a slight lateral wiggle.
std::vector<Vector3d> corridor_path() {
  std::vector<Vector3d> out;
  const Vector2d dir = Vector2d(1.0, 2.0).normalized();
  const Vector2d side(-dir.y(), dir.x());
  for (int i = 0; i <= 120; ++i) {
    const double s = 0.5 * i;
    const Vector2d p = Vector2d(3.0, -2.0) + s * dir + 0.2 * std::sin(0.3 * s) * side;
    out.emplace_back(p.x(), p.y(), 1.5);
  }
  return out;
}

std::vector<Vector3d> path_for(SceneKind kind) {
  switch (kind) {
    case SceneKind::kRoom:
      return room_path();
    case SceneKind::kCorridor:
      return corridor_path();
    case SceneKind::kStreet:
      return drive_path(1200.0);
    case SceneKind::kField:
    case SceneKind::kHighway:
      return drive_path(1500.0);
    case SceneKind::kTunnel:
      return drive_path(600.0);
  }
  return {};
}

constexpr std::array<SceneKind, 6> kAllKinds{SceneKind::kStreet,   SceneKind::kRoom,
                                             SceneKind::kCorridor, SceneKind::kField,
                                             SceneKind::kTunnel,   SceneKind::kHighway};

/// Independent reference: horizontal distance from p to a rectangle (centre, unit axis u,
/// half extents) in the xy plane.
double distance_to_rect(const Vector2d& p, const Vector2d& c, const Vector2d& u, double hu,
                        double hv) {
  const Vector2d d = p - c;
  const Vector2d v(-u.y(), u.x());
  const double du = std::max(0.0, std::abs(d.dot(u)) - hu);
  const double dv = std::max(0.0, std::abs(d.dot(v)) - hv);
  return std::sqrt(du * du + dv * dv);
}

// ---------------------------------------------------------------- generator

TEST(SceneKindNames, RoundTripAndRejects) {
  for (const SceneKind k : kAllKinds) {
    SceneKind parsed = SceneKind::kField;
    ASSERT_TRUE(parse_scene_kind(scene_kind_name(k), parsed)) << scene_kind_name(k);
    EXPECT_EQ(parsed, k);
  }
  SceneKind out = SceneKind::kRoom;
  EXPECT_FALSE(parse_scene_kind("Street", out));
  EXPECT_FALSE(parse_scene_kind("", out));
  EXPECT_FALSE(parse_scene_kind("streets", out));
  EXPECT_EQ(out, SceneKind::kRoom);
  EXPECT_EQ(scene_kind_name(SceneKind::kCorridor), "corridor");
}

/// Every primitive except horizontal floor/ground/ceiling planes keeps the clearance from every
/// path point (exact horizontal distances); the generator only builds yaw-only boxes and
/// vertical cylinders, which this also checks.
void expect_clearance(const Scene& scene, std::span<const Vector3d> path, double clearance_m) {
  for (const Rect& r : scene.rects()) {
    EXPECT_GT(std::abs(r.axis_u.cross(r.axis_v).z()), 0.9) << "non-horizontal rect";
  }
  double min_distance = kInf;
  for (const Box& b : scene.boxes()) {
    const Eigen::Matrix3d R = b.T_world_box.linear();
    ASSERT_NEAR(R(2, 2), 1.0, 1e-9) << "box not rotated about z only";
    const Vector2d c = b.T_world_box.translation().head<2>();
    const Vector2d u = R.col(0).head<2>().normalized();
    for (const Vector3d& p : path) {
      min_distance = std::min(min_distance, distance_to_rect(p.head<2>(), c, u, b.half_extents.x(),
                                                             b.half_extents.y()));
    }
  }
  for (const Cylinder& c : scene.cylinders()) {
    ASSERT_NEAR(c.axis.z(), 1.0, 1e-9) << "cylinder not vertical";
    for (const Vector3d& p : path) {
      min_distance = std::min(min_distance, (p - c.base_center).head<2>().norm() - c.radius);
    }
  }
  EXPECT_GE(min_distance, clearance_m);
}

TEST(SceneGenerator, EveryKindKeepsTheClearance) {
  for (const double clearance : {2.0, 3.5}) {
    for (const SceneKind kind : kAllKinds) {
      SCOPED_TRACE(std::string(scene_kind_name(kind)) + " clearance " + std::to_string(clearance));
      const std::vector<Vector3d> path = path_for(kind);
      const Scene scene = generate_scene({kind, 5, clearance}, path);
      EXPECT_GT(scene.size(), 6U);
      expect_clearance(scene, path, clearance);
    }
  }
}

TEST(SceneGenerator, HorizontalRaysFromThePathKeepTheClearance) {
  constexpr int kAzimuths = 720;
  for (const SceneKind kind : kAllKinds) {
    SCOPED_TRACE(scene_kind_name(kind));
    const std::vector<Vector3d> path = path_for(kind);
    const double clearance = 2.0;
    const Scene scene = generate_scene({kind, 9, clearance}, path);
    double nearest = kInf;
    for (std::size_t i = 0; i < path.size(); i += 10) {
      for (const double dz : {-1.2, -0.5, 0.0, 0.5}) {
        for (int a = 0; a < kAzimuths; ++a) {
          const double az = 2.0 * std::numbers::pi * a / kAzimuths;
          Hit h;
          const Ray ray{path[i] + Vector3d(0, 0, dz), {std::cos(az), std::sin(az), 0.0}};
          if (scene.intersect(ray, 0.0, kInf, h)) nearest = std::min(nearest, h.distance);
        }
      }
    }
    EXPECT_GE(nearest, clearance);
    EXPECT_LT(nearest, 60.0);  // there is something to see around the path
  }
}

TEST(SceneGenerator, RoomAndCorridorEncloseThePath) {
  for (const SceneKind kind : {SceneKind::kRoom, SceneKind::kCorridor}) {
    SCOPED_TRACE(scene_kind_name(kind));
    const std::vector<Vector3d> path = path_for(kind);
    const Scene scene = generate_scene({kind, 3, 1.0}, path);
    const Aabb b = scene.bounds();
    double min_z = kInf;
    for (const Vector3d& p : path) min_z = std::min(min_z, p.z());
    std::mt19937_64 rng(1);
    std::normal_distribution<double> n01(0.0, 1.0);
    for (std::size_t i = 0; i < path.size(); i += 7) {
      EXPECT_TRUE((path[i].array() > b.min.array()).all() &&
                  (path[i].array() < b.max.array()).all());
      for (int k = 0; k < 200; ++k) {
        const Ray ray = make_ray(path[i], {n01(rng), n01(rng), n01(rng)});
        Hit h;
        ASSERT_TRUE(scene.intersect(ray, 0.0, kInf, h)) << "ray escapes at path point " << i;
        EXPECT_LT(ray.direction.dot(h.normal), 0.0);
      }
      Hit down;
      ASSERT_TRUE(scene.intersect(make_ray(path[i], {0, 0, -1}), 0.0, kInf, down));
      EXPECT_NEAR(down.distance, path[i].z() - (min_z - 1.5), 1e-9);  // the floor
    }
    // Floor to ceiling at least 2.7 m, and the floor lies 1.5 m below the lowest path point.
    double floor_z = kInf;
    double ceiling_z = -kInf;
    for (const Rect& r : scene.rects()) {
      floor_z = std::min(floor_z, r.center.z());
      ceiling_z = std::max(ceiling_z, r.center.z());
    }
    EXPECT_NEAR(floor_z, min_z - 1.5, 1e-9);
    EXPECT_GE(ceiling_z - floor_z, kind == SceneKind::kRoom ? 3.0 : 2.7);
  }
}

TEST(SceneGenerator, RoomIsAtLeastSixByFiveAndFurnishedInside) {
  // A tiny path (a person standing still) still gets a full-size room.
  const std::vector<Vector3d> tiny{{1.0, 1.0, 1.6}, {1.05, 1.0, 1.6}};
  for (const auto& path : {tiny, room_path()}) {
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " path size " + std::to_string(path.size()));
      const Scene scene = generate_scene({SceneKind::kRoom, seed, 1.0}, path);
      ASSERT_EQ(scene.rects().size(), 2U);  // floor and ceiling
      const Rect& floor_rect = scene.rects()[0];
      EXPECT_GE(2.0 * std::max(floor_rect.half_u, floor_rect.half_v), 6.0 - 1e-9);
      EXPECT_GE(2.0 * std::min(floor_rect.half_u, floor_rect.half_v), 5.0 - 1e-9);
      EXPECT_GE(scene.boxes().size(), 4U + 3U);  // four walls plus some furniture
      // Furniture (everything but the four walls, which come first) stands inside the room.
      const Vector2d c = floor_rect.center.head<2>();
      for (std::size_t i = 4; i < scene.boxes().size(); ++i) {
        const Box& f = scene.boxes()[i];
        for (const double su : {-1.0, 1.0}) {
          for (const double sv : {-1.0, 1.0}) {
            const Vector3d corner =
                f.T_world_box * Vector3d(su * f.half_extents.x(), sv * f.half_extents.y(), 0.0);
            EXPECT_LE(std::abs(corner.x() - c.x()), floor_rect.half_u + 1e-9);
            EXPECT_LE(std::abs(corner.y() - c.y()), floor_rect.half_v + 1e-9);
          }
        }
      }
      for (const Cylinder& p : scene.cylinders()) {
        EXPECT_LE(std::abs(p.base_center.x() - c.x()) + p.radius, floor_rect.half_u + 1e-9);
        EXPECT_LE(std::abs(p.base_center.y() - c.y()) + p.radius, floor_rect.half_v + 1e-9);
      }
    }
  }
}

TEST(SceneGenerator, CorridorFollowsThePrincipalAxisAndIsNearlyFeatureless) {
  const std::vector<Vector3d> path = corridor_path();
  const Scene scene = generate_scene({SceneKind::kCorridor, 2, 0.8}, path);
  const Vector2d dir = Vector2d(1.0, 2.0).normalized();
  // Side walls: the two longest boxes, parallel to the walking direction.
  std::vector<Box> boxes(scene.boxes().begin(), scene.boxes().end());
  std::sort(boxes.begin(), boxes.end(), [](const Box& x, const Box& y) {
    return x.half_extents.maxCoeff() > y.half_extents.maxCoeff();
  });
  ASSERT_GE(boxes.size(), 4U);
  for (int i = 0; i < 2; ++i) {
    const Vector2d u = boxes[static_cast<std::size_t>(i)].T_world_box.linear().col(0).head<2>();
    EXPECT_GT(std::abs(u.dot(dir)), std::cos(0.05));
    EXPECT_GE(2.0 * boxes[static_cast<std::size_t>(i)].half_extents.x(), 60.0);
  }
  // Featureless: apart from floor, ceiling and 4 walls only small door-frame parts, at most
  // one door per 6 m.
  std::size_t small = 0;
  for (const Box& b : scene.boxes()) {
    if (b.half_extents.maxCoeff() < 1.2) {
      ++small;
      EXPECT_LE(std::min(b.half_extents.x(), b.half_extents.y()), 0.05 + 1e-9);
    }
  }
  EXPECT_EQ(small + 4U, scene.boxes().size());
  // The corridor runs far past the path (its end walls are out of LiDAR range): count doors
  // over its whole length, the longest wall.
  const double length_m = 2.0 * boxes[0].half_extents.x();
  EXPECT_GE(length_m, 60.0 + 2.0 * 200.0);
  EXPECT_LE(static_cast<double>(small), 4.0 * (length_m / 6.0 + 2.0));
  EXPECT_TRUE(scene.cylinders().empty());
}

TEST(SceneGenerator, StreetGroundIsOneSensorHeightBelow) {
  const std::vector<Vector3d> flat = drive_path(800.0);
  const Scene scene = generate_scene({SceneKind::kStreet, 1, 2.0}, flat);
  for (std::size_t i = 0; i < flat.size(); i += 25) {
    Hit h;
    ASSERT_TRUE(scene.intersect(make_ray(flat[i], {0, 0, -1}), 0.0, kInf, h));
    EXPECT_NEAR(h.distance, 1.8, 1e-9);
    EXPECT_FLOAT_EQ(h.reflectivity, 0.1F);
  }
  // A hilly road: 6 m amplitude over 400 m; the ground follows the path.
  std::vector<Vector3d> hilly = flat;
  for (Vector3d& p : hilly) p.z() += 6.0 * std::sin(p.x() * 2.0 * std::numbers::pi / 400.0);
  const Scene hill_scene = generate_scene({SceneKind::kStreet, 1, 2.0}, hilly);
  for (std::size_t i = 0; i < hilly.size(); i += 25) {
    Hit h;
    ASSERT_TRUE(hill_scene.intersect(make_ray(hilly[i], {0, 0, -1}), 0.0, kInf, h));
    EXPECT_NEAR(h.distance, 1.8, 0.25) << "at path point " << i;
  }
}

bool same(const Scene& a, const Scene& b) {
  if (a.size() != b.size() || a.rects().size() != b.rects().size() ||
      a.boxes().size() != b.boxes().size() || a.cylinders().size() != b.cylinders().size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.rects().size(); ++i) {
    const Rect& x = a.rects()[i];
    const Rect& y = b.rects()[i];
    if (x.center != y.center || x.axis_u != y.axis_u || x.axis_v != y.axis_v ||
        x.half_u != y.half_u || x.half_v != y.half_v ||
        x.material.reflectivity != y.material.reflectivity) {
      return false;
    }
  }
  for (std::size_t i = 0; i < a.boxes().size(); ++i) {
    const Box& x = a.boxes()[i];
    const Box& y = b.boxes()[i];
    if (x.T_world_box.matrix() != y.T_world_box.matrix() || x.half_extents != y.half_extents ||
        x.material.reflectivity != y.material.reflectivity) {
      return false;
    }
  }
  for (std::size_t i = 0; i < a.cylinders().size(); ++i) {
    const Cylinder& x = a.cylinders()[i];
    const Cylinder& y = b.cylinders()[i];
    if (x.base_center != y.base_center || x.axis != y.axis || x.radius != y.radius ||
        x.height != y.height || x.material.reflectivity != y.material.reflectivity) {
      return false;
    }
  }
  return true;
}

TEST(SceneGenerator, DeterministicPerSeed) {
  for (const SceneKind kind : kAllKinds) {
    SCOPED_TRACE(scene_kind_name(kind));
    const std::vector<Vector3d> path = path_for(kind);
    const Scene a = generate_scene({kind, 42, 2.0}, path);
    const Scene b = generate_scene({kind, 42, 2.0}, path);
    const Scene c = generate_scene({kind, 43, 2.0}, path);
    EXPECT_TRUE(same(a, b));
    EXPECT_FALSE(same(a, c));
  }
}

TEST(SceneGenerator, DegeneratePathsGiveUsableScenes) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vector3d> single_point{{5.0, 5.0, 1.8}};
  const std::vector<Vector3d> with_nan{{0, 0, 1.8}, {nan, 0, 1.8}, {1, 0, 1.8}};
  for (const SceneKind kind : kAllKinds) {
    SCOPED_TRACE(scene_kind_name(kind));
    for (const auto& path : {single_point, with_nan, std::vector<Vector3d>{}}) {
      const Scene scene = generate_scene({kind, 1, 2.0}, path);
      EXPECT_GT(scene.size(), 0U);
      const Vector3d p = path.empty() ? Vector3d(0, 0, 1.8) : path.front();
      Hit h;
      EXPECT_TRUE(scene.intersect(make_ray(p, {0, 0, -1}), 0.0, kInf, h));
    }
  }
}

TEST(SceneGenerator, KittiLengthStreetPrimitiveCountsAndTiming) {
  const std::vector<Vector3d> path = drive_path(3700.0);  // ~7400 samples
  ASSERT_GT(path.size(), 7000U);
  const auto t0 = std::chrono::steady_clock::now();
  const Scene scene = generate_scene({SceneKind::kStreet, 1, 2.0}, path);
  const double gen_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(scene.size(), 500U);
  EXPECT_LT(scene.size(), 10000U);
  std::printf(
      "[ street 3.7 km ] %zu primitives (%zu rects, %zu boxes, %zu cylinders), "
      "generated in %.3f s\n",
      scene.size(), scene.rects().size(), scene.boxes().size(), scene.cylinders().size(), gen_s);
  for (const SceneKind kind : kAllKinds) {
    const Scene s = generate_scene({kind, 1, 2.0}, path_for(kind));
    std::printf("[ %-8s ] %zu primitives (%zu rects, %zu boxes, %zu cylinders, %zu outside BVH)\n",
                std::string(scene_kind_name(kind)).c_str(), s.size(), s.rects().size(),
                s.boxes().size(), s.cylinders().size(), s.always_tested_count());
  }
  // Reflectivities vary: dark asphalt, mid facades, bright signs.
  float lo = 1.0F;
  float hi = 0.0F;
  for (const Box& b : scene.boxes()) {
    lo = std::min(lo, b.material.reflectivity);
    hi = std::max(hi, b.material.reflectivity);
  }
  EXPECT_FLOAT_EQ(scene.rects()[0].material.reflectivity, 0.1F);
  EXPECT_LT(lo, 0.3F);
  EXPECT_GE(hi, 0.9F);
}

// ---------------------------------------------------------------- hierarchy

TEST(SceneBvh, EqualsBruteForceOnAStreet) {
  const std::vector<Vector3d> path = drive_path(1200.0);
  const Scene scene = generate_scene({SceneKind::kStreet, 17, 2.0}, path);
  ASSERT_GT(scene.size(), 200U);
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<std::size_t> pick(0, path.size() - 1);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Aabb b = scene.bounds();
  int hits = 0;
  constexpr int kRays = 6000;
  for (int k = 0; k < kRays; ++k) {
    Vector3d origin = path[pick(rng)];
    if (k % 3 == 1) origin += Vector3d(u(rng) * 30.0, u(rng) * 30.0, u(rng) * 15.0);  // anywhere
    if (k % 3 == 2) origin.z() += 40.0;                                               // from above
    const Ray ray = make_ray(origin, {n01(rng), n01(rng), n01(rng)});
    const double t_min = (k % 5 == 0) ? std::abs(u(rng)) * 10.0 : 0.0;
    const double t_max = (k % 7 == 0) ? 20.0 : kInf;
    Hit fast;
    Hit slow;
    const bool hit_fast = scene.intersect(ray, t_min, t_max, fast);
    const bool hit_slow = scene.intersect_brute_force(ray, t_min, t_max, slow);
    ASSERT_EQ(hit_fast, hit_slow) << "ray " << k;
    if (!hit_fast) continue;
    ++hits;
    ASSERT_EQ(fast.primitive_id, slow.primitive_id) << "ray " << k;
    ASSERT_EQ(fast.distance, slow.distance) << "ray " << k;
    ASSERT_EQ(fast.normal, slow.normal) << "ray " << k;
  }
  EXPECT_GT(hits, kRays / 2);
  EXPECT_TRUE((b.max - b.min).minCoeff() > 10.0);
}

TEST(SceneBvh, LidarSweepSpeed) {
  const std::vector<Vector3d> path = drive_path(3700.0);
  const Scene scene = generate_scene({SceneKind::kStreet, 1, 2.0}, path);
  constexpr int kRings = 64;
  constexpr int kColumns = 1024;
  std::vector<Vector3d> directions;
  directions.reserve(kRings * kColumns);
  for (int r = 0; r < kRings; ++r) {
    const double el = (-24.8 + (2.0 + 24.8) * r / (kRings - 1)) * std::numbers::pi / 180.0;
    for (int c = 0; c < kColumns; ++c) {
      const double az = 2.0 * std::numbers::pi * c / kColumns;
      directions.emplace_back(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
    }
  }
  constexpr int kSweeps = 5;
  int hits = 0;
  int down_misses = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t cpu0 = std::clock();  // CPU time: the machine may be shared
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    const Vector3d origin = path[(sweep * 1499 + 300) % path.size()];
    for (const Vector3d& d : directions) {
      Hit h;
      if (scene.intersect(Ray{origin, d}, 0.5, 120.0, h)) {
        ++hits;
      } else if (d.z() < -0.1) {
        ++down_misses;  // the ground is within 18 m of every such ray
      }
    }
  }
  const double cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rays = static_cast<double>(kSweeps) * kRings * kColumns;
  std::printf(
      "[ bvh ] %zu primitives (%zu outside the BVH), %.0f rays: CPU %.3f s = %.2f Mrays/s "
      "= %.1f ms per 64x1024 sweep (wall %.1f ms per sweep), hit rate %.3f\n",
      scene.size(), scene.always_tested_count(), rays, cpu_s, rays / cpu_s * 1e-6,
      cpu_s / kSweeps * 1e3, wall_s / kSweeps * 1e3, hits / rays);
  EXPECT_EQ(down_misses, 0);
  EXPECT_GT(hits, static_cast<int>(0.5 * rays));
}

}  // namespace
}  // namespace liod::sim
