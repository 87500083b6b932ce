#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "liod/core/bucket_kd_tree.hpp"
#include "liod/core/ikd_tree.hpp"
#include "unit/core/point_set_utils.hpp"

namespace liod {
namespace {

using Point = BucketKdTree::Point;

using test_support::sorted;
using test_support::sq_dist;

BucketKdTree make(std::size_t leaf, float alpha = 0.7F) {
  BucketKdTreeConfig c;
  c.leaf_size = leaf;
  c.alpha_bal = alpha;
  auto t = BucketKdTree::create(c);
  EXPECT_TRUE(t.has_value()) << (t ? "" : t.error());
  return std::move(*t);
}

/// The ikd-Tree the downsampling is compared with (single-threaded, deterministic).
IkdTree make_ikd() {
  IkdTreeConfig c;
  c.background_rebuild = false;
  auto t = IkdTree::create(c);
  EXPECT_TRUE(t.has_value());
  return std::move(*t);
}

std::vector<Point> contents(const BucketKdTree& t) {
  std::vector<Point> out;
  t.flatten(out);
  return sorted(out);
}

std::vector<Point> random_cloud(std::mt19937& rng, std::size_t n, float half) {
  std::uniform_real_distribution<float> u(-half, half);
  std::vector<Point> v(n);
  for (auto& p : v) p = Point(u(rng), u(rng), u(rng));
  return v;
}

/// A wall and a floor (plane-like, as a street scan): many points share coordinates, many
/// distances tie.
std::vector<Point> plane_cloud(std::mt19937& rng, std::size_t n) {
  std::uniform_real_distribution<float> u(-10.0F, 10.0F);
  std::normal_distribution<float> noise(0.0F, 0.01F);
  std::vector<Point> v;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 2 == 0) {
      v.emplace_back(u(rng), u(rng), noise(rng));  // floor
    } else {
      v.emplace_back(std::round(u(rng) * 10.0F) / 10.0F, 4.0F,
                     std::round(u(rng) * 10.0F) / 20.0F + 5.0F);  // wall on a 10 cm grid
    }
  }
  return v;
}

/// Brute force: the squared distances, ascending, of the up to k points within max_dist.
std::vector<float> brute_knn(const std::vector<Point>& pts, const Point& q, std::size_t k,
                             float max_dist) {
  std::vector<float> d;
  for (const Point& p : pts) {
    const float d2 = sq_dist(p, q);
    if (d2 <= max_dist * max_dist) d.push_back(d2);
  }
  std::sort(d.begin(), d.end());
  d.resize(std::min(d.size(), k));
  return d;
}

/// Every query's k-NN equals brute force over the tree's content (distances exactly; the
/// returned points are in the map at the distance they claim).
void expect_knn_exact(const BucketKdTree& t, const std::vector<Point>& queries) {
  const std::vector<Point> pts = contents(t);
  std::vector<Point> out;
  std::vector<float> d2;
  for (const std::size_t k : {1U, 5U, 20U}) {
    for (const float r : {0.7F, 5.0F, 1000.0F}) {
      for (const Point& q : queries) {
        const std::size_t n = t.knn(q, k, r, out, d2);
        ASSERT_EQ(n, out.size());
        ASSERT_EQ(d2, brute_knn(pts, q, k, r)) << "k " << k << " r " << r;
        for (std::size_t i = 0; i < n; ++i) {
          ASSERT_EQ(d2[i], sq_dist(out[i], q));
          ASSERT_TRUE(std::binary_search(pts.begin(), pts.end(), out[i], test_support::less_xyz));
        }
      }
    }
  }
}

void expect_box_search_exact(const BucketKdTree& t, std::mt19937& rng, float half) {
  const std::vector<Point> pts = contents(t);
  std::uniform_real_distribution<float> u(-half, half);
  std::uniform_real_distribution<float> side(0.0F, half);
  std::vector<Point> out;
  for (int i = 0; i < 40; ++i) {
    const Point lo(u(rng), u(rng), u(rng));
    const Aabb3f box{lo, lo + Point(side(rng), side(rng), side(rng))};
    std::vector<Point> want;
    for (const Point& p : pts) {
      if (box.contains(p)) want.push_back(p);
    }
    ASSERT_EQ(t.box_search(box, out), want.size());
    ASSERT_EQ(sorted(out), want);
  }
}

void expect_valid(const BucketKdTree& t) {
  const auto ok = t.check_invariants();
  ASSERT_TRUE(ok.has_value()) << ok.error();
}

TEST(BucketKdTree, EmptyTreeAnswersNothing) {
  BucketKdTree t;
  std::vector<Point> out{Point::Ones()};
  std::vector<float> d2{1.0F};
  EXPECT_EQ(t.knn(Point::Zero(), 5, 10.0F, out, d2), 0U);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(d2.empty());
  EXPECT_EQ(t.box_search(Aabb3f{Point::Constant(-1.0F), Point::Constant(1.0F)}, out), 0U);
  EXPECT_EQ(t.delete_box(Aabb3f{Point::Constant(-1.0F), Point::Constant(1.0F)}), 0U);
  const std::vector<Point> some{Point::Zero()};
  EXPECT_EQ(t.delete_points(some), 0U);
  EXPECT_EQ(t.size(), 0U);
  EXPECT_EQ(t.max_depth(), 0U);
  expect_valid(t);
  t.build({});
  EXPECT_EQ(t.size(), 0U);
  expect_valid(t);
}

TEST(BucketKdTree, RejectsBadConfigs) {
  BucketKdTreeConfig c;
  c.leaf_size = 3;
  EXPECT_FALSE(BucketKdTree::validate(c).has_value());
  c.leaf_size = 65;
  EXPECT_FALSE(BucketKdTree::validate(c).has_value());
  c = {};
  c.alpha_bal = 0.5F;
  EXPECT_FALSE(BucketKdTree::validate(c).has_value());
  c = {};
  c.downsample_side_m = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(BucketKdTree::create(c).has_value());
  EXPECT_TRUE(BucketKdTree::validate({}).has_value());
}

TEST(BucketKdTree, KnnAndBoxSearchMatchBruteForceAfterBuildAndInserts) {
  for (const std::size_t leaf : {4U, 16U, 32U}) {
    SCOPED_TRACE(leaf);
    std::mt19937 rng(7);
    BucketKdTree t = make(leaf);
    t.build(random_cloud(rng, 3000, 10.0F));
    expect_valid(t);
    expect_knn_exact(t, random_cloud(rng, 60, 12.0F));
    EXPECT_EQ(t.add_points(random_cloud(rng, 3000, 10.0F), false), 3000U);
    EXPECT_EQ(t.size(), 6000U);
    expect_valid(t);
    expect_knn_exact(t, random_cloud(rng, 60, 12.0F));
    expect_box_search_exact(t, rng, 10.0F);
  }
}

TEST(BucketKdTree, KnnIsExactOnPlaneLikeClouds) {
  std::mt19937 rng(3);
  BucketKdTree t = make(16);
  const std::vector<Point> cloud = plane_cloud(rng, 6000);
  t.add_points(std::span(cloud).first(3000), false);
  t.build(std::vector<Point>(cloud.begin() + 3000, cloud.end()));
  t.add_points(std::span(cloud).first(3000), false);
  EXPECT_EQ(t.size(), 6000U);
  expect_valid(t);
  std::vector<Point> queries = random_cloud(rng, 40, 10.0F);
  for (std::size_t i = 0; i < 40; ++i) queries.push_back(cloud[i * 101] + Point(0, 0, 0.05F));
  expect_knn_exact(t, queries);
  expect_box_search_exact(t, rng, 10.0F);
}

TEST(BucketKdTree, SortedInsertsStayBalanced) {
  // Points arriving along a line (a vehicle driving): every insert lands in the same corner.
  BucketKdTree t = make(16);
  std::vector<Point> line;
  for (int i = 0; i < 20000; ++i) {
    line.emplace_back(0.05F * static_cast<float>(i), std::sin(0.1F * static_cast<float>(i)), 0.0F);
  }
  t.add_points(line, false);
  expect_valid(t);
  EXPECT_GT(t.stats().rebuilds, 0U);
  // 20000 / 8 leaves at the worst fill: a balanced tree is about 12 levels deep; alpha 0.7
  // allows log(2500) / log(1 / 0.7) ~ 22.
  EXPECT_LE(t.max_depth(), 24U);
  std::mt19937 rng(5);
  std::vector<Point> queries;
  for (int i = 0; i < 50; ++i) queries.push_back(line[static_cast<std::size_t>(i) * 397]);
  expect_knn_exact(t, queries);
}

TEST(BucketKdTree, DeletesMatchBruteForceAndKeepTheInvariants) {
  std::mt19937 rng(11);
  BucketKdTree t = make(16);
  std::vector<Point> cloud = random_cloud(rng, 8000, 10.0F);
  t.build(cloud);
  std::uniform_real_distribution<float> u(-10.0F, 8.0F);
  std::size_t expected = cloud.size();
  for (int i = 0; i < 30; ++i) {
    const Point lo(u(rng), u(rng), u(rng));
    const Aabb3f box{lo, lo + Point(2.0F, 2.0F, 3.0F)};
    const auto in_box = static_cast<std::size_t>(
        std::count_if(cloud.begin(), cloud.end(), [&](const Point& p) { return box.contains(p); }));
    ASSERT_EQ(t.delete_box(box), in_box);
    std::erase_if(cloud, [&](const Point& p) { return box.contains(p); });
    expected -= in_box;
    ASSERT_EQ(t.size(), expected);
    expect_valid(t);
  }
  // A slab sweep, as the map's cube moves (most of the tree goes).
  for (float x = -10.0F; x < 4.0F; x += 1.0F) {
    t.delete_box(Aabb3f{Point(x, -100.0F, -100.0F), Point(x + 1.0F, 100.0F, 100.0F)});
    std::erase_if(cloud, [&](const Point& p) { return p.x() >= x && p.x() <= x + 1.0F; });
    expect_valid(t);
  }
  // Point deletes: the first hundred points, twice (the second time nothing is left).
  const std::vector<Point> doomed(cloud.begin(), cloud.begin() + 100);
  EXPECT_EQ(t.delete_points(doomed), 100U);
  EXPECT_EQ(t.delete_points(doomed), 0U);
  cloud.erase(cloud.begin(), cloud.begin() + 100);
  EXPECT_EQ(contents(t), sorted(cloud));
  expect_valid(t);
  expect_knn_exact(t, random_cloud(rng, 50, 11.0F));
  expect_box_search_exact(t, rng, 10.0F);
  // Refill the emptied side: reinserts after deletes rebalance.
  t.add_points(random_cloud(rng, 6000, 10.0F), false);
  expect_valid(t);
  const std::size_t all = t.size();
  EXPECT_EQ(t.delete_box(Aabb3f{Point::Constant(-100.0F), Point::Constant(100.0F)}), all);
  EXPECT_EQ(t.size(), 0U);
  expect_valid(t);
}

TEST(BucketKdTree, DuplicatesSplitAndDeleteTogether) {
  BucketKdTree t = make(8);
  const std::vector<Point> same(300, Point(1.0F, 2.0F, 3.0F));
  t.add_points(same, false);
  t.add_points(std::vector<Point>{Point(1.0F, 2.0F, 3.5F)}, false);
  expect_valid(t);
  std::vector<Point> out;
  std::vector<float> d2;
  ASSERT_EQ(t.knn(Point(1.0F, 2.0F, 3.0F), 5, 1.0F, out, d2), 5U);
  EXPECT_EQ(d2, std::vector<float>(5, 0.0F));
  EXPECT_EQ(t.delete_points(std::vector<Point>{Point(1.0F, 2.0F, 3.0F)}), 300U);
  EXPECT_EQ(t.size(), 1U);
  expect_valid(t);
}

TEST(BucketKdTree, DownsampledInsertsKeepWhatTheIkdTreeKeeps) {
  for (const std::size_t leaf : {8U, 32U}) {
    SCOPED_TRACE(leaf);
    std::mt19937 rng(21);
    BucketKdTree t = make(leaf);
    IkdTree ikd = make_ikd();
    // Some voxels start with several points (plain inserts), as after a build.
    const std::vector<Point> base = random_cloud(rng, 2000, 6.0F);
    t.add_points(base, false);
    ikd.add_points(base, false);
    for (int batch = 0; batch < 6; ++batch) {
      std::vector<Point> scan = random_cloud(rng, 3000, 6.0F);
      // Repeats and points on voxel faces (ties between existing and new points).
      for (std::size_t i = 0; i < 200; ++i) scan.push_back(scan[i * 7]);
      for (std::size_t i = 0; i < 200; ++i) scan.push_back((scan[i] * 2.0F).array().round() / 2.0F);
      const std::size_t added_ikd = ikd.add_points(scan, true);
      ASSERT_EQ(t.add_points_downsampled(scan, KnnHints{}), added_ikd) << "batch " << batch;
      std::vector<Point> want;
      ikd.flatten(want);
      ASSERT_EQ(contents(t), sorted(want)) << "batch " << batch;
      expect_valid(t);
    }
    expect_knn_exact(t, random_cloud(rng, 30, 6.0F));
  }
}

TEST(BucketKdTree, HintedInsertsKeepWhatTheIkdTreeKeeps) {
  std::mt19937 rng(31);
  BucketKdTree t = make(16);
  IkdTree ikd = make_ikd();
  const std::vector<Point> first = random_cloud(rng, 3000, 8.0F);
  t.add_points(first, true);
  ikd.add_points(first, true);
  constexpr std::size_t kK = 5;
  for (int batch = 0; batch < 12; ++batch) {
    const std::vector<Point> scan = random_cloud(rng, 1500, 8.0F + static_cast<float>(batch));
    const float max_dist = batch % 2 == 0 ? 5.0F : 0.4F;  // full and short hint lists
    std::mt19937 rng_t(100 + static_cast<unsigned>(batch));
    std::mt19937 rng_i = rng_t;
    const test_support::Hints ht = test_support::make_hints(t, scan, kK, max_dist, 0.05F, rng_t);
    const test_support::Hints hi = test_support::make_hints(ikd, scan, kK, max_dist, 0.05F, rng_i);
    const bool stale = batch % 5 == 4;  // hints of another version: ignored
    const KnnHints kt{ht.queries, ht.neighbors, ht.counts,
                      kK,         max_dist,     stale ? t.version() + 1 : t.version()};
    const KnnHints ki{hi.queries, hi.neighbors, hi.counts, kK, max_dist, ikd.version()};
    const std::uint64_t before = t.version();
    const std::size_t added = t.add_points_downsampled(scan, kt);
    EXPECT_NE(t.version(), before);
    const std::size_t added_ikd = ikd.add_points_downsampled(scan, ki);
    // The full path counts a point that a nearer one of the batch replaces later; the hinted
    // path inserts the nearer one only. The maps agree either way.
    if (!stale) {
      ASSERT_EQ(added, added_ikd) << "batch " << batch;
    }
    std::vector<Point> want;
    ikd.flatten(want);
    ASSERT_EQ(contents(t), sorted(want)) << "batch " << batch;
    expect_valid(t);
  }
}

TEST(BucketKdTree, NonFinitePointsAndQueriesAreSkipped) {
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const std::vector<Point> pts{Point(0, 0, 0),    Point(kNan, 0, 0),  Point(1, 0, 0),
                               Point(0, kInf, 0), Point(0, 0, -kInf), Point(2, 0, 0)};
  BucketKdTree t;
  t.build(pts);
  EXPECT_EQ(t.size(), 3U);
  EXPECT_EQ(t.add_points(pts, false), 3U);
  // Every finite one finds its voxel holding two copies of itself: not added, and the voxel
  // reduced to one point (the ikd-Tree's rule).
  EXPECT_EQ(t.add_points(pts, true), 0U);
  EXPECT_EQ(t.size(), 3U);
  expect_valid(t);
  std::vector<Point> out;
  std::vector<float> d2;
  EXPECT_EQ(t.knn(Point(kNan, 0, 0), 3, 10.0F, out, d2), 0U);
  EXPECT_EQ(t.knn(Point(0, 0, 0), 3, -1.0F, out, d2), 0U);
  EXPECT_EQ(t.delete_box(Aabb3f{Point(kNan, 0, 0), Point(1, 1, 1)}), 0U);
  // k larger than the size: every point, nearest first.
  ASSERT_EQ(t.knn(Point(0.2F, 0, 0), 50, 100.0F, out, d2), 3U);
  EXPECT_TRUE(std::is_sorted(d2.begin(), d2.end()));
  EXPECT_EQ(d2.back(), sq_dist(Point(2, 0, 0), Point(0.2F, 0, 0)));
  // max_dist is inclusive.
  ASSERT_EQ(t.knn(Point(0, 0, 0), 10, 1.0F, out, d2), 2U);
}

TEST(BucketKdTree, MemoryIsCountedAndReused) {
  std::mt19937 rng(2);
  BucketKdTree t = make(32);
  const std::vector<Point> cloud = random_cloud(rng, 20000, 20.0F);
  t.build(cloud);
  const BucketKdTreeStats s = t.stats();
  EXPECT_EQ(s.points, 20000U);
  EXPECT_GE(s.leaves * 32, s.points);
  EXPECT_GT(s.memory_bytes, s.points * sizeof(Point));
  // Deleting and reinserting the same points reuses the freed nodes and buckets.
  t.delete_box(Aabb3f{Point(-20, -20, -20), Point(0, 20, 20)});
  const std::size_t bytes = t.memory_bytes();
  std::vector<Point> left_half;
  for (const Point& p : cloud) {
    if (p.x() <= 0.0F) left_half.push_back(p);
  }
  t.add_points(left_half, false);
  EXPECT_EQ(t.size(), 20000U);
  expect_valid(t);
  EXPECT_LE(t.memory_bytes(), bytes + bytes / 2);
}

}  // namespace
}  // namespace liod
