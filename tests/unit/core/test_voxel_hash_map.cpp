#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <list>
#include <random>
#include <vector>

#include "liod/core/ikd_tree.hpp"
#include "liod/core/voxel_hash_map.hpp"
#include "unit/core/point_set_utils.hpp"

namespace liod {
namespace {

using Point = VoxelHashMap::Point;
using Key = std::array<std::int64_t, 3>;

using test_support::centre_sq_dist;
using test_support::sorted;
using test_support::sq_dist;

std::vector<Point> contents(const VoxelHashMap& map) {
  std::vector<Point> out;
  map.flatten(out);
  return sorted(out);
}

/// floor(p / side) per axis in double, as the header documents for the downsample box.
Key box_of(const Point& p, double side) {
  return test_support::voxel_of(p, side);
}

/// The voxel: the box index divided by m, rounded down.
Key voxel_of(const Point& p, double box_side, int m) {
  Key k = box_of(p, box_side);
  for (auto& c : k) {
    c = static_cast<std::int64_t>(std::floor(static_cast<double>(c) / m));
  }
  return k;
}

VoxelHashMap make(VoxelHashMapConfig c) {
  auto m = VoxelHashMap::create(c);
  EXPECT_TRUE(m.has_value()) << (m ? "" : m.error());
  return std::move(*m);
}

/// Brute-force k-NN over `pts` (optionally only those whose voxel passes `keep`): the squared
/// distances, ascending, of the up to k points within max_dist.
template <class Keep>
std::vector<float> brute_knn(const std::vector<Point>& pts, const Point& q, std::size_t k,
                             float max_dist, Keep keep) {
  std::vector<float> d;
  for (const Point& p : pts) {
    const float d2 = sq_dist(p, q);
    if (d2 <= max_dist * max_dist && keep(p)) {
      d.push_back(d2);
    }
  }
  std::sort(d.begin(), d.end());
  d.resize(std::min(d.size(), k));
  return d;
}

std::vector<float> brute_knn(const std::vector<Point>& pts, const Point& q, std::size_t k,
                             float max_dist) {
  return brute_knn(pts, q, k, max_dist, [](const Point&) { return true; });
}

/// Checks one knn() answer for its contract: sorted, distances true, every point in the map.
void expect_well_formed(const std::vector<Point>& map_pts, const Point& q,
                        const std::vector<Point>& out, const std::vector<float>& d2,
                        float max_dist) {
  ASSERT_EQ(out.size(), d2.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(d2[i], sq_dist(out[i], q));
    EXPECT_LE(d2[i], max_dist * max_dist);
    if (i > 0) {
      EXPECT_LE(d2[i - 1], d2[i]);
    }
    EXPECT_NE(std::find(map_pts.begin(), map_pts.end(), out[i]), map_pts.end());
  }
}

std::vector<Point> uniform_cloud(std::mt19937& rng, std::size_t n, float half_m) {
  std::uniform_real_distribution<float> u(-half_m, half_m);
  std::vector<Point> pts;
  for (std::size_t i = 0; i < n; ++i) {
    pts.emplace_back(u(rng), u(rng), u(rng));
  }
  return pts;
}

/// A LiDAR-like cloud: one sweep ray-cast from 1.8 m above a street floor between two facades
/// (y = +-8 m) with a box in front, 0.02 m range noise: dense near the sensor, sparse far off.
std::vector<Point> lidar_cloud(std::mt19937& rng, float origin_x) {
  std::normal_distribution<float> noise(0.0F, 0.02F);
  const Point o(origin_x, 0.0F, 1.8F);
  std::vector<Point> out;
  for (int c = 0; c < 512; ++c) {
    const float az = 6.2831853F * static_cast<float>(c) / 512.0F;
    for (int r = 0; r < 32; ++r) {
      const float el = (-16.0F + static_cast<float>(r)) * 0.0174533F;
      const Point d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      float t = std::numeric_limits<float>::infinity();
      if (d.z() < 0.0F) t = -o.z() / d.z();
      if (d.y() != 0.0F) {
        const float tw = ((d.y() > 0.0F ? 8.0F : -8.0F) - o.y()) / d.y();
        if (tw > 0.0F && tw < t) t = tw;
      }
      if (d.x() > 0.0F) {  // a 2 m wide box face at x = origin + 6 m, |y| < 1 m
        const float tb = 6.0F / d.x();
        const Point hit = o + tb * d;
        if (tb < t && std::abs(hit.y()) < 1.0F && hit.z() < 2.0F) t = tb;
      }
      if (t < 60.0F) out.push_back(o + (t + noise(rng)) * d);
    }
  }
  return out;
}

TEST(VoxelHashMap, BadConfigIsRejectedWithTheFieldNamed) {
  struct Case {
    VoxelHashMapConfig c;
    const char* field;
  };
  std::vector<Case> cases;
  auto with = [](auto edit) {
    VoxelHashMapConfig c;
    edit(c);
    return c;
  };
  cases.push_back({with([](auto& c) { c.downsample_side_m = 0.0F; }), "downsample_side_m"});
  cases.push_back({with([](auto& c) { c.downsample_side_m = NAN; }), "downsample_side_m"});
  cases.push_back({with([](auto& c) { c.voxel_side_m = -1.0F; }), "voxel_side_m"});
  cases.push_back({with([](auto& c) { c.voxel_side_m = 0.7F; }), "voxel_side_m"});
  cases.push_back({with([](auto& c) { c.voxel_side_m = 0.25F; }), "voxel_side_m"});
  cases.push_back({with([](auto& c) { c.voxel_side_m = 3.5F; }), "voxel_side_m"});
  cases.push_back({with([](auto& c) { c.max_points_per_voxel = 256; }), "max_points_per_voxel"});
  cases.push_back(
      {with([](auto& c) { c.neighborhood = static_cast<VoxelNeighborhood>(9); }), "neighborhood"});
  cases.push_back(
      {with([](auto& c) { c.capacity_voxels = (std::size_t{1} << 30U) + 1; }), "capacity_voxels"});
  for (const Case& k : cases) {
    const auto m = VoxelHashMap::create(k.c);
    ASSERT_FALSE(m.has_value()) << k.field;
    EXPECT_NE(m.error().find(k.field), std::string::npos) << m.error();
  }
  VoxelHashMapConfig ok;
  ok.downsample_side_m = 0.15F;
  ok.voxel_side_m = 0.45F;  // 3 boxes, not exact in float
  const auto m = VoxelHashMap::create(ok);
  ASSERT_TRUE(m.has_value()) << m.error();
  EXPECT_EQ(m->max_points_per_voxel(), 27U);
  EXPECT_FLOAT_EQ(m->voxel_side(), 0.45F);
}

/// Within the 27-voxel pattern's guaranteed radius (the voxel side) the k-NN is exact: every
/// brute-force neighbour at most voxel_side() away comes back, in order, for m = 1 and m = 2.
void check_exact_within_side(const std::vector<Point>& pts, const std::vector<Point>& queries,
                             float ds, float side) {
  VoxelHashMapConfig c;
  c.downsample_side_m = ds;
  c.voxel_side_m = side;
  c.neighborhood = VoxelNeighborhood::kCube27;
  c.max_points_per_voxel = 255;
  VoxelHashMap map = make(c);
  map.build(pts);
  ASSERT_EQ(map.size(), pts.size());
  ASSERT_FLOAT_EQ(map.guaranteed_radius(), side);
  std::vector<Point> out;
  std::vector<float> d2;
  const float inf = std::numeric_limits<float>::infinity();
  std::size_t checked = 0;
  for (const Point& q : queries) {
    for (const float max_dist : {inf, side, 0.5F * side}) {
      const std::size_t n = map.knn(q, 8, max_dist, out, d2);
      ASSERT_EQ(n, out.size());
      expect_well_formed(pts, q, out, d2, max_dist);
      const std::vector<float> exact = brute_knn(pts, q, 8, max_dist);
      for (std::size_t i = 0; i < exact.size() && exact[i] <= side * side; ++i) {
        ASSERT_LT(i, n) << "neighbour " << i << " at " << std::sqrt(exact[i]) << " m missed";
        EXPECT_EQ(d2[i], exact[i]);
        ++checked;
      }
      if (max_dist <= side) {
        EXPECT_EQ(n, exact.size());  // all of them lie within the guaranteed radius
      }
    }
  }
  EXPECT_GT(checked, queries.size());  // the check was not vacuous
}

TEST(VoxelHashMap, Knn27IsExactWithinTheVoxelSideOnRandomPoints) {
  std::mt19937 rng(11);
  const std::vector<Point> pts = uniform_cloud(rng, 3000, 4.0F);
  const std::vector<Point> queries = uniform_cloud(rng, 300, 4.5F);
  check_exact_within_side(pts, queries, 0.5F, 0.5F);
  check_exact_within_side(pts, queries, 0.25F, 0.5F);
}

TEST(VoxelHashMap, Knn27IsExactWithinTheVoxelSideOnLidarPoints) {
  std::mt19937 rng(12);
  const std::vector<Point> pts = lidar_cloud(rng, 0.0F);
  std::vector<Point> queries = lidar_cloud(rng, 0.7F);
  queries.resize(std::min<std::size_t>(queries.size(), 600));
  ASSERT_GT(pts.size(), 5000U);
  check_exact_within_side(pts, queries, 0.5F, 0.5F);
  check_exact_within_side(pts, queries, 0.25F, 0.5F);
}

/// The smaller patterns return exactly the brute-force k-NN among the points of their voxels.
TEST(VoxelHashMap, KnnOfEachPatternIsBruteForceOverThePatternsVoxels) {
  std::mt19937 rng(13);
  const std::vector<Point> pts = lidar_cloud(rng, 0.0F);
  const std::vector<Point> queries = uniform_cloud(rng, 400, 10.0F);
  for (const auto pattern :
       {VoxelNeighborhood::kFaces7, VoxelNeighborhood::kEdges19, VoxelNeighborhood::kCube27}) {
    VoxelHashMapConfig c;
    c.voxel_side_m = 1.0F;  // m = 2, 0.5 m boxes
    c.neighborhood = pattern;
    c.max_points_per_voxel = 255;
    VoxelHashMap map = make(c);
    map.build(pts);
    ASSERT_EQ(map.stats().dropped_full, 0U);
    const auto max_nonzero = pattern == VoxelNeighborhood::kFaces7    ? 1
                             : pattern == VoxelNeighborhood::kEdges19 ? 2
                                                                      : 3;
    std::vector<Point> out;
    std::vector<float> d2;
    std::size_t found = 0;
    for (const Point& q : queries) {
      const Key qv = voxel_of(q, 0.5, 2);
      auto in_pattern = [&](const Point& p) {
        const Key pv = voxel_of(p, 0.5, 2);
        int nonzero = 0;
        for (std::size_t i = 0; i < 3; ++i) {
          const std::int64_t d = pv[i] - qv[i];
          if (d < -1 || d > 1) return false;
          nonzero += d != 0 ? 1 : 0;
        }
        return nonzero <= max_nonzero;
      };
      for (const float max_dist : {5.0F, 0.6F}) {
        map.knn(q, 5, max_dist, out, d2);
        expect_well_formed(pts, q, out, d2, max_dist);
        EXPECT_EQ(d2, brute_knn(pts, q, 5, max_dist, in_pattern))
            << "pattern " << static_cast<int>(pattern);
        found += out.size();
      }
    }
    EXPECT_GT(found, queries.size());
  }
}

TEST(VoxelHashMap, KnnOfBadQueriesIsEmpty) {
  VoxelHashMap map;
  std::vector<Point> out{Point::Zero()};
  std::vector<float> d2{1.0F};
  EXPECT_EQ(map.knn(Point::Zero(), 5, 5.0F, out, d2), 0U);  // empty map
  EXPECT_TRUE(out.empty() && d2.empty());
  const std::vector<Point> one{Point(0.1F, 0.1F, 0.1F)};
  map.add_points(one, false);
  EXPECT_EQ(map.knn(Point(NAN, 0.0F, 0.0F), 5, 5.0F, out, d2), 0U);
  EXPECT_EQ(map.knn(Point::Zero(), 0, 5.0F, out, d2), 0U);
  EXPECT_EQ(map.knn(Point::Zero(), 5, -1.0F, out, d2), 0U);
  EXPECT_EQ(map.knn(Point::Zero(), 5, 5.0F, out, d2), 1U);
  EXPECT_EQ(map.knn(Point::Zero(), 5, 0.1F, out, d2), 0U);  // 0.17 m away
}

/// Brute-force model of FAST-LIO2's downsampled insert (as written in IkdTree's header): of the
/// box's points and p only the one nearest the box centre stays; ties favour the existing point.
struct DownsampleModel {
  double side;
  std::vector<Point> pts;

  bool insert(const Point& p) {
    const Key k = box_of(p, side);
    const double d_new = centre_sq_dist(p, k, side);
    for (Point& q : pts) {  // at most one point per box in a downsampled map
      if (box_of(q, side) == k) {
        if (d_new < centre_sq_dist(q, k, side)) {
          q = p;
          return true;
        }
        return false;
      }
    }
    pts.push_back(p);
    return true;
  }
};

TEST(VoxelHashMap, DownsampledInsertKeepsThePointNearestEachBoxCentre) {
  for (const float side : {0.5F, 1.0F, 1.5F}) {  // m = 1, 2, 3 boxes of 0.5 m
    std::mt19937 rng(21);
    VoxelHashMapConfig c;
    c.voxel_side_m = side;
    VoxelHashMap map = make(c);
    DownsampleModel model{0.5, {}};
    auto ikd =
        IkdTree::create(IkdTreeConfig{.downsample_side_m = 0.5F, .background_rebuild = false});
    ASSERT_TRUE(ikd.has_value());
    for (int batch = 0; batch < 6; ++batch) {
      std::vector<Point> pts = uniform_cloud(rng, 1500, 3.0F);
      pts.push_back(pts.front());             // an exact duplicate: the existing stays
      pts.emplace_back(0.25F, 0.25F, 0.25F);  // a box centre: wins over anything
      std::size_t model_added = 0;
      for (const Point& p : pts) model_added += model.insert(p) ? 1 : 0;
      EXPECT_EQ(map.add_points(pts, true), model_added);
      ikd->add_points(pts, true);
      ASSERT_TRUE(map.check_invariants(true).has_value()) << map.check_invariants(true).error();
      const std::vector<Point> got = contents(map);
      ASSERT_EQ(got, sorted(model.pts)) << "side " << side << " batch " << batch;
      std::vector<Point> from_ikd;
      ikd->flatten(from_ikd);
      EXPECT_EQ(got, sorted(from_ikd));
    }
    EXPECT_EQ(map.stats().dropped_full, 0U);
    EXPECT_EQ(map.size(), model.pts.size());
    EXPECT_GT(map.memory_bytes(), map.size() * sizeof(Point));
  }
}

TEST(VoxelHashMap, PlainInsertFillsVoxelsUpToTheirSlotAndCountsDrops) {
  VoxelHashMapConfig c;
  c.max_points_per_voxel = 2;
  VoxelHashMap map = make(c);
  const std::vector<Point> pts{Point(0.1F, 0.1F, 0.1F), Point(0.2F, 0.1F, 0.1F),
                               Point(0.3F, 0.1F, 0.1F), Point(0.6F, 0.1F, 0.1F),
                               Point(NAN, 0.0F, 0.0F),  Point(1e30F, 0.0F, 0.0F)};
  EXPECT_EQ(map.add_points(pts, false), 3U);
  EXPECT_EQ(map.size(), 3U);
  EXPECT_EQ(map.voxel_count(), 2U);
  EXPECT_EQ(map.stats().dropped_full, 1U);
  EXPECT_EQ(map.stats().dropped_invalid, 2U);
  EXPECT_TRUE(map.check_invariants(false).has_value());
}

TEST(VoxelHashMap, BoxSearchDeleteBoxAndDeletePointsMatchBruteForce) {
  std::mt19937 rng(31);
  std::vector<Point> model = uniform_cloud(rng, 4000, 6.0F);
  const std::vector<Point> scan = lidar_cloud(rng, 0.0F);
  model.insert(model.end(), scan.begin(), scan.end());
  VoxelHashMapConfig c;
  c.voxel_side_m = 1.0F;
  c.max_points_per_voxel = 255;
  VoxelHashMap map = make(c);
  map.build(model);
  ASSERT_EQ(map.size(), model.size());
  std::uniform_real_distribution<float> u(-8.0F, 8.0F);
  std::uniform_real_distribution<float> extent(0.0F, 4.0F);
  for (int i = 0; i < 40; ++i) {
    Aabb3f box;
    box.min = Point(u(rng), u(rng), u(rng));
    box.max = box.min + Point(extent(rng), extent(rng), extent(rng));
    if (i % 10 == 0) {  // a trimming slab: a face of a huge cube
      box.min = Point(u(rng), -1e9F, -1e9F);
      box.max = Point(box.min.x() + 1.0F, 1e9F, 1e9F);
    }
    // box_search first: exactly the model's points in the box (as sets).
    std::vector<Point> found;
    std::vector<Point> inside;
    for (const Point& p : model) {
      if (box.contains(p)) inside.push_back(p);
    }
    EXPECT_EQ(map.box_search(box, found), inside.size());
    EXPECT_EQ(sorted(found), sorted(inside)) << i;
    const auto before = model.size();
    std::erase_if(model, [&](const Point& p) { return box.contains(p); });
    EXPECT_EQ(map.delete_box(box), before - model.size());
  }
  Aabb3f empty;
  empty.min = Point(1.0F, 0.0F, 0.0F);
  empty.max = Point(0.0F, 1.0F, 1.0F);
  EXPECT_EQ(map.delete_box(empty), 0U);
  ASSERT_TRUE(map.check_invariants(false).has_value()) << map.check_invariants(false).error();
  EXPECT_EQ(contents(map), sorted(model));

  std::vector<Point> doomed(model.begin(), model.begin() + 500);
  doomed.emplace_back(100.0F, 100.0F, 100.0F);  // not in the map
  const std::size_t before = model.size();
  std::erase_if(model, [&](const Point& p) {
    return std::find(doomed.begin(), doomed.end(), p) != doomed.end();
  });
  EXPECT_EQ(map.delete_points(doomed), before - model.size());
  EXPECT_EQ(contents(map), sorted(model));
  ASSERT_TRUE(map.check_invariants(false).has_value()) << map.check_invariants(false).error();

  // Voxels freed by the deletes are reused: inserting again needs no new pool chunk.
  const std::size_t slots = map.stats().slot_points;
  map.add_points(doomed, false);
  EXPECT_EQ(map.stats().slot_points, slots);
}

/// The LRU cap forgets the voxels least recently inserted into, as a list model says.
TEST(VoxelHashMap, CapacityEvictsTheLeastRecentlyInsertedVoxel) {
  VoxelHashMapConfig c;
  c.voxel_side_m = 1.0F;
  c.downsample_side_m = 1.0F;
  c.capacity_voxels = 8;
  c.max_points_per_voxel = 4;
  VoxelHashMap map = make(c);
  std::mt19937 rng(41);
  std::uniform_int_distribution<int> cell(0, 15);
  std::list<int> lru;  // front = most recent; cell i is the voxel at x = i
  std::size_t evicted = 0;
  for (int step = 0; step < 400; ++step) {
    const int i = cell(rng);
    const std::vector<Point> p{Point(static_cast<float>(i) + 0.5F, 0.5F, 0.5F)};
    map.add_points(p, true);
    const auto it = std::find(lru.begin(), lru.end(), i);
    if (it != lru.end()) {
      lru.erase(it);
    } else if (lru.size() == 8) {
      lru.pop_back();
      ++evicted;
    }
    lru.push_front(i);
    ASSERT_TRUE(map.check_invariants(true).has_value()) << map.check_invariants(true).error();
    std::vector<Point> expect;
    for (const int j : lru) expect.emplace_back(static_cast<float>(j) + 0.5F, 0.5F, 0.5F);
    ASSERT_EQ(contents(map), sorted(expect)) << "step " << step;
  }
  EXPECT_EQ(map.stats().evicted_voxels, evicted);
  EXPECT_GT(evicted, 50U);
}

}  // namespace
}  // namespace liod
