// FreeSpaceCarver: a map with a "ghost" (a box the map has and the world no longer does), scans
// ray-cast in the world without it: the ghost's points are deleted after carve_misses scans,
// while the static ground, wall, a static box and points hidden behind the wall all stay.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "liod/core/free_space_carver.hpp"
#include "liod/core/ikd_tree.hpp"
#include "liod/core/odometry_config.hpp"
#include "liod/core/voxel_hash_map.hpp"

namespace liod {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

struct Box {
  Vector3d min;
  Vector3d max;
  bool contains(const Vector3f& p, double pad = 1e-3) const {
    const Vector3d q = p.cast<double>();
    return (q.array() >= min.array() - pad).all() && (q.array() <= max.array() + pad).all();
  }
};

/// Nearest hit of the ray o + t d (t > 0) with the boxes (slab test); infinity when none.
double cast(const std::vector<Box>& boxes, const Vector3d& o, const Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  for (const Box& b : boxes) {
    double t0 = 0.0;
    double t1 = best;
    for (int a = 0; a < 3; ++a) {
      const double inv = 1.0 / d[a];
      double ta = (b.min[a] - o[a]) * inv;
      double tb = (b.max[a] - o[a]) * inv;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 <= t1 && t0 > 0.0) best = t0;
  }
  return best;
}

/// Points on the faces of a box on a grid of `step` [m].
void sample_faces(const Box& b, double step, std::vector<Vector3f>& out) {
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3;
    const int v = (a + 2) % 3;
    for (double s = b.min[u]; s <= b.max[u] + 1e-9; s += step) {
      for (double t = b.min[v]; t <= b.max[v] + 1e-9; t += step) {
        for (const double w : {b.min[a], b.max[a]}) {
          Vector3d p;
          p[a] = w;
          p[u] = s;
          p[v] = t;
          out.push_back(p.cast<float>());
        }
      }
    }
  }
}

/// A sweep of a 0.35 deg x 0.5 deg sensor (azimuth -70..70, elevation -25..15 deg) at `origin`
/// (LiDAR axes = map axes), in the LiDAR frame, out to 60 m.
std::vector<LidarPoint> sweep(const std::vector<Box>& world, const Vector3d& origin) {
  std::vector<LidarPoint> out;
  for (double el = -25.0; el <= 15.0; el += 0.5) {
    for (double az = -70.0; az <= 70.0; az += 0.35) {
      const Vector3d d(std::cos(el * kDegToRad) * std::cos(az * kDegToRad),
                       std::cos(el * kDegToRad) * std::sin(az * kDegToRad),
                       std::sin(el * kDegToRad));
      const double t = cast(world, origin, d);
      if (!(t < 60.0)) continue;
      LidarPoint p;
      const Vector3d q = t * d;
      p.x = static_cast<float>(q.x());
      p.y = static_cast<float>(q.y());
      p.z = static_cast<float>(q.z());
      out.push_back(p);
    }
  }
  return out;
}

struct Counts {
  std::size_t ghost = 0;
  std::size_t ground = 0;
  std::size_t wall = 0;
  std::size_t parked = 0;
  std::size_t hidden = 0;
};

/// The carver on either map structure (local_map.hpp): it reads and deletes through the map's
/// box search and point deletion, so the outcome must not depend on the structure.
class FreeSpaceCarverOn : public ::testing::TestWithParam<MapStructure> {
 protected:
  static LocalMap make_map() {
    if (GetParam() == MapStructure::kVoxelHash) {
      VoxelHashMapConfig c;
      c.voxel_side_m = 1.0F;
      c.max_points_per_voxel = 255;  // build() keeps every point of these 0.25 m samplings
      auto m = VoxelHashMap::create(c);
      EXPECT_TRUE(m.has_value()) << m.error();
      return LocalMap(std::move(*m));
    }
    auto t = IkdTree::create(IkdTreeConfig{});
    EXPECT_TRUE(t.has_value()) << t.error();
    return LocalMap(std::move(*t));
  }
};

TEST_P(FreeSpaceCarverOn, DeletesAGhostButNotStaticStructure) {
  const Box ground{{-5, -12, -0.1}, {28, 12, 0.0}};
  const Box wall{{20, -12, 0.0}, {20.2, 12, 5}};
  const Box parked{{12, 2, 0.0}, {13.5, 3, 1.2}};  // a static box, in the map and the world
  const Box ghost{{8, -1, 0.3}, {10, 1, 1.8}};     // in the map only: it drove away
  const Box hidden{{22, -3, 0.0}, {23, 3, 2.0}};   // behind the wall: never seen, never missed
  std::vector<Vector3f> map_points;
  for (const Box* b : {&ground, &wall, &parked, &ghost, &hidden})
    sample_faces(*b, 0.25, map_points);
  LocalMap map = make_map();
  map.build(map_points);
  auto count = [&] {
    std::vector<Vector3f> pts;
    map.flatten(pts);
    Counts c;
    for (const Vector3f& p : pts) {
      if (ghost.contains(p))
        ++c.ghost;
      else if (parked.contains(p))
        ++c.parked;
      else if (hidden.contains(p))
        ++c.hidden;
      else if (wall.contains(p))
        ++c.wall;
      else if (ground.contains(p))
        ++c.ground;
    }
    return c;
  };
  const Counts before = count();
  ASSERT_GT(before.ghost, 200U);

  CarveConfig cfg;
  cfg.misses = 3;
  FreeSpaceCarver carver(cfg);
  const std::vector<Box> world = {ground, wall, parked, hidden};
  std::size_t deleted = 0;
  for (int k = 0; k < 4; ++k) {
    // The sensor drives along x, 1.5 m above the ground.
    const Vector3d origin(0.5 * k, 0.2 * k, 1.5);
    const std::vector<LidarPoint> scan = sweep(world, origin);
    const CarveStats st = carver.carve(map, Eigen::Matrix3d::Identity(), origin, scan);
    deleted += st.deleted;
    const Counts c = count();
    std::printf("scan %d: %zu tested, %zu missed, %zu deleted; ghost %zu of %zu left\n", k,
                st.tested, st.missed, st.deleted, c.ghost, before.ghost);
    if (k < 2) {
      EXPECT_EQ(st.deleted, 0U) << "deleted before carve_misses scans saw through it";
    }
  }
  const Counts after = count();
  EXPECT_EQ(after.wall, before.wall);
  EXPECT_EQ(after.parked, before.parked);
  EXPECT_EQ(after.hidden, before.hidden);
  EXPECT_EQ(after.ground, before.ground);
  // Every ghost point that the rays passed: its faces towards the sensor and its top, and the
  // far faces too (they lie in front of the ground and wall behind them). Only points on the
  // underside's edges near the ground may remain within the margin of the ground returns.
  EXPECT_LT(after.ghost, before.ghost / 10) << after.ghost << " of " << before.ghost;
  EXPECT_EQ(deleted, before.ghost - after.ghost);
}

TEST_P(FreeSpaceCarverOn, AMapPointSeenAgainForgetsItsMisses) {
  // A box that is there on alternate scans (a door opening and closing) is never deleted with
  // carve_misses 2: each scan that sees it resets its count.
  const Box ground{{-5, -12, -0.1}, {28, 12, 0.0}};
  const Box wall{{20, -12, 0.0}, {20.2, 12, 5}};
  const Box door{{8, -1, 0.0}, {8.2, 1, 2.0}};
  std::vector<Vector3f> map_points;
  sample_faces(door, 0.25, map_points);
  sample_faces(wall, 0.25, map_points);
  LocalMap map = make_map();
  map.build(map_points);
  const std::size_t n0 = map.valid_size();
  CarveConfig cfg;
  cfg.misses = 2;
  FreeSpaceCarver carver(cfg);
  const Vector3d origin(0, 0, 1.5);
  for (int k = 0; k < 6; ++k) {
    const std::vector<Box> world =
        k % 2 == 0 ? std::vector<Box>{ground, wall} : std::vector<Box>{ground, wall, door};
    carver.carve(map, Eigen::Matrix3d::Identity(), origin, sweep(world, origin));
  }
  EXPECT_EQ(map.valid_size(), n0);
  // Two misses in a row delete it (the door's face towards the sensor and more).
  for (int k = 0; k < 2; ++k) {
    carver.carve(map, Eigen::Matrix3d::Identity(), origin, sweep({ground, wall}, origin));
  }
  EXPECT_LT(map.valid_size(), n0);
}

TEST_P(FreeSpaceCarverOn, OffDoesNothing) {
  CarveConfig cfg;
  cfg.misses = 0;
  FreeSpaceCarver carver(cfg);
  EXPECT_FALSE(carver.enabled());
  LocalMap map = make_map();
  const std::vector<Vector3f> pts = {Vector3f(5, 0, 0)};
  map.build(pts);
  const std::vector<LidarPoint> scan(1, LidarPoint{20.0F, 0.0F, 0.0F});
  const CarveStats st = carver.carve(map, Eigen::Matrix3d::Identity(), Vector3d::Zero(), scan);
  EXPECT_EQ(st.tested, 0U);
  EXPECT_EQ(map.valid_size(), 1U);
}

INSTANTIATE_TEST_SUITE_P(Maps, FreeSpaceCarverOn,
                         ::testing::Values(MapStructure::kIkdTree, MapStructure::kVoxelHash),
                         [](const ::testing::TestParamInfo<MapStructure>& i) {
                           return i.param == MapStructure::kIkdTree ? std::string("IkdTree")
                                                                    : std::string("VoxelHash");
                         });

}  // namespace
}  // namespace liod
