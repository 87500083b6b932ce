#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <ostream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "liod/core/ikd_tree.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/types/executor.hpp"
#include "unit/core/point_set_utils.hpp"

namespace liod {
namespace {

using Point = IkdTree::Point;
using Key = std::array<std::int64_t, 3>;

using test_support::centre_sq_dist;
using test_support::less_xyz;
using test_support::sorted;
using test_support::sq_dist;
using test_support::voxel_of;

/// Brute-force model of the map: the multiset of valid points.
struct Oracle {
  std::vector<Point> pts;

  void insert(const Point& p) { pts.push_back(p); }

  /// [ikd] Sec. III-B downsampling, written independently: of the voxel's points and p only the
  /// one nearest to the voxel centre stays; ties favour existing points, then smallest (x, y, z).
  bool insert_downsampled(const Point& p, double side) {
    const Key k = voxel_of(p, side);
    const float near = static_cast<float>(side);
    std::vector<std::size_t> in_voxel;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      // The cheap distance test only skips the exact index test for points that cannot match.
      if ((pts[i] - p).cwiseAbs().maxCoeff() <= near && voxel_of(pts[i], side) == k) {
        in_voxel.push_back(i);
      }
    }
    if (in_voxel.empty()) {
      pts.push_back(p);
      return true;
    }
    const auto better = [&](const Point& a, const Point& b) {
      const double da = centre_sq_dist(a, k, side);
      const double db = centre_sq_dist(b, k, side);
      return da < db || (da == db && less_xyz(a, b));
    };
    Point best = pts[in_voxel[0]];
    for (const std::size_t i : in_voxel) {
      if (better(pts[i], best)) {
        best = pts[i];
      }
    }
    const bool new_wins = centre_sq_dist(p, k, side) < centre_sq_dist(best, k, side);
    for (auto it = in_voxel.rbegin(); it != in_voxel.rend(); ++it) {
      pts[*it] = pts.back();
      pts.pop_back();
    }
    pts.push_back(new_wins ? p : best);
    return new_wins;
  }

  /// IkdTree::add_points on the oracle: the points added.
  std::size_t add_points(const std::vector<Point>& batch, bool downsample, double side) {
    std::size_t added = 0;
    for (const Point& p : batch) {
      if (downsample) {
        added += insert_downsampled(p, side) ? 1U : 0U;
      } else {
        insert(p);
        ++added;
      }
    }
    return added;
  }

  std::size_t delete_if(const auto& pred) {
    const std::size_t before = pts.size();
    std::erase_if(pts, pred);
    return before - pts.size();
  }
  std::size_t delete_box(const Aabb3f& b) {
    return delete_if([&b](const Point& q) { return b.contains(q); });
  }
  std::size_t delete_point(const Point& p) {
    return delete_if([&p](const Point& q) { return q == p; });
  }

  std::vector<std::pair<float, Point>> knn(const Point& q, std::size_t k, float max_dist) const {
    const float max_sq = std::min(max_dist * max_dist, std::numeric_limits<float>::max());
    std::vector<std::pair<float, Point>> all;
    for (const Point& p : pts) {
      const float d = sq_dist(p, q);
      if (d <= max_sq) {
        all.emplace_back(d, p);
      }
    }
    const auto by_dist = [](const auto& a, const auto& b) {
      return a.first < b.first || (a.first == b.first && less_xyz(a.second, b.second));
    };
    const std::size_t n = std::min(all.size(), k);
    std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(n), all.end(),
                      by_dist);
    all.resize(n);
    return all;
  }

  std::vector<Point> box(const Aabb3f& b) const {
    std::vector<Point> out;
    for (const Point& p : pts) {
      if (b.contains(p)) {
        out.push_back(p);
      }
    }
    return sorted(out);
  }

  std::vector<Point> radius(const Point& c, float r) const {
    std::vector<Point> out;
    for (const Point& p : pts) {
      if (sq_dist(p, c) <= r * r) {
        out.push_back(p);
      }
    }
    return sorted(out);
  }
};

/// kNN result equal to the oracle's: identical sorted squared distances, and identical points
/// except that among points exactly at the last distance any may be returned.
void expect_knn_matches(const IkdTree& tree, const Oracle& oracle, const Point& q, std::size_t k,
                        float max_dist, const std::string& where) {
  std::vector<Point> pts;
  std::vector<float> d2;
  const std::size_t n = tree.knn(q, k, max_dist, pts, d2);
  const auto want = oracle.knn(q, k, max_dist);
  ASSERT_EQ(n, want.size()) << where;
  ASSERT_EQ(pts.size(), n) << where;
  ASSERT_EQ(d2.size(), n) << where;
  std::vector<Point> got_inner;
  std::vector<Point> want_inner;
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_EQ(d2[i], want[i].first) << where << " rank " << i;
    ASSERT_EQ(sq_dist(pts[i], q), d2[i]) << where << " rank " << i;
    if (d2[i] < d2[n - 1]) {
      got_inner.push_back(pts[i]);
      want_inner.push_back(want[i].second);
    } else {
      ASSERT_NE(std::find(oracle.pts.begin(), oracle.pts.end(), pts[i]), oracle.pts.end())
          << where << " rank " << i << " returned a point not in the map";
    }
  }
  ASSERT_EQ(sorted(got_inner), sorted(want_inner)) << where;
}

void expect_same_content(const IkdTree& tree, const Oracle& oracle, const std::string& where) {
  ASSERT_EQ(tree.valid_size(), oracle.pts.size()) << where;
  std::vector<Point> flat;
  tree.flatten(flat);
  ASSERT_EQ(sorted(flat), sorted(oracle.pts)) << where;
}

void expect_invariants(const IkdTree& tree, const std::string& where) {
  const auto ok = tree.check_invariants();
  ASSERT_TRUE(ok.has_value()) << where << ": " << ok.error();
}

/// The executor the tests' trees rebuild on: a lane thread, as in the daemon (so that tools/test
/// runs the background rebuilds under ThreadSanitizer).
Executor& lane_thread() {
  static runtime::ThreadExecutor executor({.pool_threads = 0, .background_lane = true});
  return executor;
}

IkdTree make_tree(const IkdTreeConfig& cfg, Executor& executor = lane_thread()) {
  auto t = IkdTree::create(cfg, executor);
  EXPECT_TRUE(t.has_value()) << t.error();
  return std::move(*t);
}

Point random_point(std::mt19937& rng, float extent) {
  std::uniform_real_distribution<float> u(0.0F, extent);
  return {u(rng), u(rng), u(rng)};
}

std::size_t ceil_log2(std::size_t n) {
  std::size_t d = 0;
  while ((std::size_t{1} << d) < n) {
    ++d;
  }
  return d;
}

TEST(IkdTreeConfigTest, RejectsBadValuesNamingTheField) {
  const auto expect_bad = [](IkdTreeConfig c, const std::string& field) {
    const auto r = IkdTree::validate(c);
    ASSERT_FALSE(r.has_value()) << field;
    EXPECT_NE(r.error().find(field), std::string::npos) << r.error();
    EXPECT_FALSE(IkdTree::create(c).has_value()) << field;
  };
  IkdTreeConfig c;
  EXPECT_TRUE(IkdTree::validate(c).has_value());
  c.downsample_side_m = 0.0F;
  expect_bad(c, "downsample_side_m");
  c = {};
  c.downsample_side_m = std::numeric_limits<float>::quiet_NaN();
  expect_bad(c, "downsample_side_m");
  c = {};
  c.alpha_bal = 1.0F;
  expect_bad(c, "alpha_bal");
  c = {};
  c.alpha_bal = 0.4F;
  expect_bad(c, "alpha_bal");
  c = {};
  c.alpha_del = 0.0F;
  expect_bad(c, "alpha_del");
  c = {};
  c.min_check_size = 2;
  expect_bad(c, "min_check_size");
  c = {};
  c.background_rebuild_min_size = 0;
  expect_bad(c, "background_rebuild_min_size");
  c = {};
  c.reserve_nodes = (std::size_t{1} << 28) + 1;
  expect_bad(c, "reserve_nodes");
}

TEST(IkdTreeTest, EmptyTreeAnswersNothing) {
  IkdTree tree;
  std::vector<Point> pts;
  std::vector<float> d2;
  EXPECT_EQ(tree.knn(Point::Zero(), 5, 10.0F, pts, d2), 0U);
  EXPECT_TRUE(pts.empty());
  EXPECT_EQ(tree.delete_box({Point::Constant(-1.0F), Point::Constant(1.0F)}), 0U);
  EXPECT_EQ(tree.box_search({Point::Constant(-1.0F), Point::Constant(1.0F)}, pts), 0U);
  EXPECT_EQ(tree.size(), 0U);
  EXPECT_EQ(tree.max_depth(), 0U);
  expect_invariants(tree, "empty");
}

TEST(IkdTreeTest, BuildIsBalancedAndHoldsTheInput) {
  std::mt19937 rng(1);
  std::vector<Point> input;
  for (int i = 0; i < 5000; ++i) {
    input.push_back(random_point(rng, 50.0F));
  }
  input.push_back(input[7]);  // a duplicate is kept as its own point
  IkdTree tree;
  tree.build(input);
  EXPECT_EQ(tree.size(), input.size());
  EXPECT_EQ(tree.valid_size(), input.size());
  EXPECT_EQ(tree.max_depth(), ceil_log2(input.size() + 1));
  EXPECT_EQ(tree.unbalanced_nodes(), 0U);
  expect_invariants(tree, "after build");
  std::vector<Point> flat;
  tree.flatten(flat);
  EXPECT_EQ(sorted(flat), sorted(input));
  const IkdTreeStats s = tree.stats();
  EXPECT_EQ(s.tree_nodes, input.size());
  EXPECT_EQ(s.deleted_points, 0U);
  EXPECT_GE(s.pool_nodes, input.size());
  EXPECT_GE(s.pool_bytes, input.size() * 64U);
}

TEST(IkdTreeTest, NonFiniteInputIsIgnored) {
  IkdTree tree;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<Point> pts = {{1.0F, 2.0F, 3.0F}, {nan, 0.0F, 0.0F}, {0.0F, inf, 0.0F}};
  tree.build(pts);
  EXPECT_EQ(tree.valid_size(), 1U);
  EXPECT_EQ(tree.add_points(pts, false), 1U);
  EXPECT_EQ(tree.valid_size(), 2U);
  // The voxel holds the point twice; a downsampled insert of it leaves one copy.
  EXPECT_EQ(tree.add_points(pts, true), 0U);
  EXPECT_EQ(tree.valid_size(), 1U);
  EXPECT_EQ(tree.add_points(pts, false), 1U);
  std::vector<Point> out;
  std::vector<float> d2;
  EXPECT_EQ(tree.knn({nan, 0.0F, 0.0F}, 3, 10.0F, out, d2), 0U);
  EXPECT_EQ(tree.knn(Point::Zero(), 3, nan, out, d2), 0U);
  EXPECT_EQ(tree.delete_box({Point::Constant(nan), Point::Constant(nan)}), 0U);
  EXPECT_EQ(tree.box_search({Point::Constant(nan), Point::Constant(nan)}, out), 0U);
  EXPECT_EQ(tree.valid_size(), 2U);
  EXPECT_EQ(tree.knn(Point::Zero(), 1000000000000ULL, inf, out, d2), 2U);
  expect_invariants(tree, "non-finite");
}

TEST(IkdTreeTest, InsertOnlyKeepsEveryNodeBalanced) {
  IkdTreeConfig cfg;
  cfg.background_rebuild = false;
  IkdTree tree = make_tree(cfg);
  std::mt19937 rng(2);
  // Sorted insertion along x is the worst case for an unbalanced k-d tree.
  std::vector<Point> batch;
  for (int b = 0; b < 40; ++b) {
    batch.clear();
    for (int i = 0; i < 100; ++i) {
      const Point r = random_point(rng, 1.0F);
      batch.emplace_back(static_cast<float>(b * 100 + i), r.y(), r.z());
    }
    ASSERT_EQ(tree.add_points(batch, false), batch.size());
    ASSERT_EQ(tree.unbalanced_nodes(), 0U) << "batch " << b;
    expect_invariants(tree, "batch " + std::to_string(b));
  }
  EXPECT_EQ(tree.size(), 4000U);
  EXPECT_GT(tree.stats().rebuilds_in_place, 0U);
  // alpha_bal = 0.6 bounds the depth by log(n) / log(1 / 0.6), plus the unchecked small subtrees.
  EXPECT_LE(tree.max_depth(), 2U * ceil_log2(4000U) + 4U);
}

TEST(IkdTreeTest, DownsampledInsertKeepsOnePointPerVoxelNearestTheCentre) {
  IkdTreeConfig cfg;
  cfg.downsample_side_m = 1.0F;
  cfg.background_rebuild = false;
  IkdTree tree = make_tree(cfg);
  Oracle oracle;
  std::mt19937 rng(3);
  std::vector<Point> batch;
  for (int b = 0; b < 60; ++b) {
    batch.clear();
    for (int i = 0; i < 80; ++i) {
      // Points on a coarse lattice collide in voxels, and some land on voxel borders exactly.
      Point p = random_point(rng, 8.0F);
      if (i % 5 == 0) {
        p = p.array().round().matrix();
      }
      batch.push_back(p);
    }
    std::size_t want_added = 0;
    for (const Point& p : batch) {
      want_added += oracle.insert_downsampled(p, cfg.downsample_side_m) ? 1U : 0U;
    }
    ASSERT_EQ(tree.add_points(batch, true), want_added) << "batch " << b;
    expect_same_content(tree, oracle, "batch " + std::to_string(b));
    std::vector<Point> flat;
    tree.flatten(flat);
    std::map<Key, int> per_voxel;
    for (const Point& p : flat) {
      ASSERT_EQ(++per_voxel[voxel_of(p, cfg.downsample_side_m)], 1) << "two points in a voxel";
    }
  }
  expect_invariants(tree, "end");
  EXPECT_LE(tree.valid_size(), 9U * 9U * 9U);  // voxels of [0, 8]^3
}

using test_support::Hints;
using test_support::make_hints;

TEST(IkdTreeTest, HintedDownsampledInsertMatchesTheOracle) {
  for (const bool background : {false, true}) {
    IkdTreeConfig cfg;
    cfg.downsample_side_m = 0.5F;
    cfg.background_rebuild = background;
    cfg.background_rebuild_min_size = 200;
    IkdTree tree = make_tree(cfg);
    Oracle oracle;
    std::mt19937 rng(11);
    std::vector<Point> batch;
    for (int b = 0; b < 40; ++b) {
      batch.clear();
      for (int i = 0; i < 150; ++i) {
        // A drifting cloud: part of each batch lands in voxels the map already holds.
        Point p = random_point(rng, 6.0F) + Point(0.1F * static_cast<float>(b), 0.0F, 0.0F);
        if (i % 7 == 0) p = (2.0F * p).array().round().matrix() / 2.0F;  // on voxel borders
        batch.push_back(p);
      }
      // Small k and a short limit exercise both proofs of an empty voxel and the full path.
      const std::size_t k = b % 2 == 0 ? 5U : 2U;
      const float max_dist = b % 3 == 0 ? 0.6F : 3.0F;
      const Hints h = make_hints(tree, batch, k, max_dist, 0.03F, rng);
      KnnHints hints;
      hints.queries = h.queries;
      hints.neighbors = h.neighbors;
      hints.counts = h.counts;
      hints.k = k;
      hints.max_dist_m = max_dist;
      hints.tree_version = b % 10 == 9 ? tree.version() + 1 : tree.version();  // stale: ignored
      for (const Point& p : batch) oracle.insert_downsampled(p, cfg.downsample_side_m);
      const std::uint64_t before = tree.version();
      const std::size_t added = tree.add_points_downsampled(batch, hints);
      EXPECT_LE(added, batch.size());
      EXPECT_NE(tree.version(), before);
      expect_same_content(tree, oracle, "batch " + std::to_string(b));
    }
    tree.sync_rebuild();
    expect_same_content(tree, oracle, "end");
    expect_invariants(tree, "end");
  }
}

TEST(IkdTreeTest, VersionChangesOnlyWithTheContent) {
  IkdTree tree;
  const std::uint64_t v0 = tree.version();
  const std::vector<Point> pts = {{0.0F, 0.0F, 0.0F}, {1.0F, 1.0F, 1.0F}};
  tree.add_points(pts, false);
  const std::uint64_t v1 = tree.version();
  EXPECT_NE(v1, v0);
  Aabb3f far;
  far.min = Point::Constant(10.0F);
  far.max = Point::Constant(11.0F);
  EXPECT_EQ(tree.delete_box(far), 0U);
  EXPECT_EQ(tree.version(), v1);
  std::vector<Point> out;
  std::vector<float> sq;
  tree.knn(pts[0], 2, 5.0F, out, sq);
  EXPECT_EQ(tree.version(), v1);
  EXPECT_EQ(tree.delete_points(std::span<const Point>(pts.data(), 1)), 1U);
  EXPECT_NE(tree.version(), v1);
}

struct SequenceParams {
  bool background = false;
  std::size_t n_max = 1500;
  std::uint32_t seed = 0;
};

void PrintTo(const SequenceParams& p, std::ostream* os) {
  *os << (p.background ? "background" : "in-place") << " n_max=" << p.n_max << " seed=" << p.seed;
}

class IkdTreeSequenceTest : public ::testing::TestWithParam<SequenceParams> {};

/// Thousands of random operations, every query checked against the brute-force oracle.
TEST_P(IkdTreeSequenceTest, MatchesBruteForceOracle) {
  const SequenceParams prm = GetParam();
  IkdTreeConfig cfg;
  cfg.downsample_side_m = 0.7F;
  cfg.background_rebuild = prm.background;
  cfg.background_rebuild_min_size = prm.n_max;
  IkdTree tree = make_tree(cfg);
  Oracle oracle;
  std::mt19937 rng(prm.seed);
  constexpr float kExtent = 20.0F;
  std::vector<Point> initial;
  for (int i = 0; i < 1500; ++i) {
    initial.push_back(random_point(rng, kExtent));
  }
  tree.build(initial);
  oracle.pts = initial;

  std::uniform_int_distribution<int> op_dist(0, 99);
  std::uniform_real_distribution<float> unit(0.0F, 1.0F);
  std::vector<Point> batch;
  std::vector<Point> found;
  constexpr int kOps = 3000;
  for (int op = 0; op < kOps; ++op) {
    const std::string where = "op " + std::to_string(op);
    const int kind = op_dist(rng);
    if (kind < 25) {
      const bool downsample = kind < 12;
      batch.clear();
      const int n = 1 + static_cast<int>(unit(rng) * 60.0F);
      const Point centre = random_point(rng, kExtent);
      for (int i = 0; i < n; ++i) {
        Point p = centre + (random_point(rng, 4.0F).array() - 2.0F).matrix();
        if (!oracle.pts.empty() && unit(rng) < 0.1F) {
          p = oracle.pts[static_cast<std::size_t>(unit(rng) * 0.999F *
                                                  static_cast<float>(oracle.pts.size()))];
        }
        batch.push_back(p);
      }
      const std::size_t want = oracle.add_points(batch, downsample, cfg.downsample_side_m);
      ASSERT_EQ(tree.add_points(batch, downsample), want) << where;
    } else if (kind < 33) {
      const Point lo = random_point(rng, kExtent);
      const Point size = random_point(rng, unit(rng) < 0.2F ? 12.0F : 4.0F);
      const Aabb3f box{lo, lo + size};
      ASSERT_EQ(tree.delete_box(box), oracle.delete_box(box)) << where;
    } else if (kind < 40) {
      batch.clear();
      for (int i = 0; i < 10 && !oracle.pts.empty(); ++i) {
        batch.push_back(oracle.pts[static_cast<std::size_t>(
            unit(rng) * 0.999F * static_cast<float>(oracle.pts.size()))]);
      }
      batch.push_back(random_point(rng, kExtent));  // almost surely absent
      std::size_t want = 0;
      for (const Point& p : batch) {
        want += oracle.delete_point(p);
      }
      ASSERT_EQ(tree.delete_points(batch), want) << where;
    } else if (kind < 80) {
      const Point q = random_point(rng, kExtent + 4.0F) - Point::Constant(2.0F);
      const std::size_t k = 1 + static_cast<std::size_t>(unit(rng) * 20.0F);
      const float max_dist =
          unit(rng) < 0.3F ? std::numeric_limits<float>::infinity() : unit(rng) * 3.0F;
      expect_knn_matches(tree, oracle, q, k, max_dist, where);
    } else if (kind < 90) {
      const Point lo = random_point(rng, kExtent);
      const Aabb3f box{lo, lo + random_point(rng, 5.0F)};
      tree.box_search(box, found);
      ASSERT_EQ(sorted(found), oracle.box(box)) << where;
    } else if (kind < 97) {
      const Point c = random_point(rng, kExtent);
      const float r = unit(rng) * 3.0F;
      tree.radius_search(c, r, found);
      ASSERT_EQ(sorted(found), oracle.radius(c, r)) << where;
    } else {
      tree.sync_rebuild();
      ASSERT_FALSE(tree.rebuild_in_progress()) << where;
    }
    ASSERT_EQ(tree.valid_size(), oracle.pts.size()) << where;
    if (op % 100 == 0) {
      expect_invariants(tree, where);
    }
  }
  tree.sync_rebuild();
  expect_invariants(tree, "end");
  expect_same_content(tree, oracle, "end");
  const IkdTreeStats s = tree.stats();
  EXPECT_GT(s.rebuilds_in_place + s.rebuilds_background, 0U);
  if (prm.background) {
    EXPECT_GT(s.rebuilds_background, 0U);
  } else {
    EXPECT_EQ(s.rebuilds_background, 0U);
  }
  EXPECT_EQ(s.tree_nodes, s.valid_points + s.deleted_points);
}

INSTANTIATE_TEST_SUITE_P(
    Modes, IkdTreeSequenceTest,
    ::testing::Values(SequenceParams{false, 1500, 11}, SequenceParams{false, 1500, 12},
                      SequenceParams{true, 48, 13}, SequenceParams{true, 48, 14},
                      SequenceParams{true, 300, 15}),
    [](const ::testing::TestParamInfo<SequenceParams>& case_info) {
      return std::string(case_info.param.background ? "Background" : "InPlace") + "Nmax" +
             std::to_string(case_info.param.n_max) + "Seed" + std::to_string(case_info.param.seed);
    });

/// Operations that arrive while a background job holds a subtree are applied to the live tree
/// (queries see them at once) and replayed onto the rebuilt subtree before the swap; the test
/// hook holds the job on any executor.
void expect_operations_during_a_rebuild_replayed(Executor& executor) {
  IkdTreeConfig cfg;
  cfg.background_rebuild = true;
  cfg.background_rebuild_min_size = 500;
  cfg.downsample_side_m = 0.5F;
  IkdTree tree = make_tree(cfg, executor);
  Oracle oracle;
  std::mt19937 rng(21);
  for (int i = 0; i < 4000; ++i) {
    oracle.insert(random_point(rng, 10.0F));
  }
  tree.build(oracle.pts);
  tree.hold_background_rebuilds_for_testing(true);
  // Deleting most of the map violates alpha_del at the root: a background rebuild starts.
  const Aabb3f big{Point::Constant(-1.0F), Point(8.0F, 11.0F, 11.0F)};
  ASSERT_EQ(tree.delete_box(big), oracle.delete_box(big));
  ASSERT_TRUE(tree.rebuild_in_progress());
  const std::size_t replayed_before = tree.stats().replayed_ops;

  std::vector<Point> batch;
  for (int round = 0; round < 20; ++round) {
    const std::string where = "round " + std::to_string(round);
    batch.clear();
    for (int i = 0; i < 50; ++i) {
      batch.push_back(random_point(rng, 10.0F));
    }
    const bool downsample = round % 2 == 0;
    const std::size_t want = oracle.add_points(batch, downsample, cfg.downsample_side_m);
    ASSERT_EQ(tree.add_points(batch, downsample), want) << where;
    const Point lo = random_point(rng, 10.0F);
    const Aabb3f box{lo, lo + Point::Constant(1.5F)};
    ASSERT_EQ(tree.delete_box(box), oracle.delete_box(box)) << where;
    const std::vector<Point> victims = {oracle.pts.front(), oracle.pts.back()};
    std::size_t want_deleted = 0;
    for (const Point& v : victims) {
      want_deleted += oracle.delete_point(v);
    }
    ASSERT_EQ(tree.delete_points(victims), want_deleted) << where;
    for (int q = 0; q < 10; ++q) {
      expect_knn_matches(tree, oracle, random_point(rng, 10.0F), 5, 2.0F, where);
    }
    ASSERT_TRUE(tree.rebuild_in_progress()) << where;
    expect_invariants(tree, where);
  }
  tree.sync_rebuild();
  EXPECT_FALSE(tree.rebuild_in_progress());
  const IkdTreeStats s = tree.stats();
  EXPECT_GE(s.rebuilds_background, 1U);
  EXPECT_GT(s.replayed_ops, replayed_before);
  expect_invariants(tree, "after swap");
  expect_same_content(tree, oracle, "after swap");
  for (int q = 0; q < 50; ++q) {
    expect_knn_matches(tree, oracle, random_point(rng, 10.0F), 5, 2.0F, "after swap");
  }
}

TEST(IkdTreeBackgroundTest, OperationsDuringARebuildAreReplayed) {
  expect_operations_during_a_rebuild_replayed(lane_thread());
}

TEST(IkdTreeBackgroundTest, OperationsDuringARebuildAreReplayedInline) {
  expect_operations_during_a_rebuild_replayed(inline_executor());
}

// A background rebuild orders points in its job and links them into the old subtree's nodes at
// the swap: the pool never holds a second copy of the rebuilt subtree, so the nodes it has ever
// touched stay at the largest tree size (plus what one batch can add before its rebuilds).
// swap_only_on_sync: the tree's shape depends only on the operations and the sync points, not
// on when the job finishes, nor on the executor. Tree B holds its rebuilds until each sync (so
// every rebuild finishes late); tree A lets them run on the lane thread at once (so rebuilds
// finish while writes continue); tree C runs them on the inline executor (each done when it is
// posted). Same operations, same sync points -> the same tree, point for point.
TEST(IkdTreeBackgroundTest, SwapOnlyOnSyncMakesTheTreeIndependentOfTiming) {
  IkdTreeConfig cfg;
  cfg.background_rebuild = true;
  cfg.background_rebuild_min_size = 300;
  cfg.swap_only_on_sync = true;
  IkdTree a = make_tree(cfg);
  IkdTree b = make_tree(cfg);
  IkdTree c = make_tree(cfg, inline_executor());
  std::mt19937 rng(91);
  std::vector<Point> batch;
  std::size_t rebuilds_seen = 0;
  for (int step = 0; step < 300; ++step) {
    const float x0 = 0.05F * static_cast<float>(step);
    batch.clear();
    for (int i = 0; i < 40; ++i) batch.push_back(random_point(rng, 10.0F) + Point(x0, 0.0F, 0.0F));
    b.hold_background_rebuilds_for_testing(true);
    for (IkdTree* t : {&a, &b, &c}) {
      t->add_points(batch, false);
      t->delete_box({Point::Constant(-1e3F), Point(x0 - 2.0F, 1e3F, 1e3F)});
    }
    if (a.rebuild_in_progress()) ++rebuilds_seen;
    ASSERT_EQ(a.rebuild_in_progress(), b.rebuild_in_progress()) << "step " << step;
    ASSERT_EQ(a.rebuild_in_progress(), c.rebuild_in_progress()) << "step " << step;
    if (step % 3 == 2) {  // the fixed sync points
      for (IkdTree* t : {&a, &b, &c}) t->sync_rebuild();
    }
  }
  for (IkdTree* t : {&a, &b, &c}) t->sync_rebuild();
  EXPECT_GT(rebuilds_seen, 5U) << "the sequence must exercise background rebuilds";
  EXPECT_EQ(a.stats().rebuilds_background, c.stats().rebuilds_background);
  std::vector<Point> fa;
  std::vector<Point> fb;
  std::vector<Point> fc;
  a.flatten(fa);
  b.flatten(fb);
  c.flatten(fc);
  ASSERT_EQ(fa.size(), fb.size());
  EXPECT_TRUE(fa == fb) << "same operations and sync points, different trees";
  EXPECT_TRUE(fa == fc) << "same operations and sync points, lane thread and inline differ";
  EXPECT_EQ(a.stats().tree_nodes, b.stats().tree_nodes);
  EXPECT_EQ(a.stats().tree_nodes, c.stats().tree_nodes);
  expect_invariants(a, "a");
  expect_invariants(b, "b");
  expect_invariants(c, "c");
}

TEST(IkdTreeBackgroundTest, RebuildsDoNotRaiseThePoolHighWaterMark) {
  IkdTreeConfig cfg;
  cfg.background_rebuild = true;
  cfg.background_rebuild_min_size = 500;
  IkdTree tree = make_tree(cfg);
  Oracle oracle;
  std::mt19937 rng(77);
  for (int i = 0; i < 4000; ++i) {
    oracle.insert(random_point(rng, 10.0F));
  }
  tree.build(oracle.pts);
  EXPECT_EQ(tree.stats().touched_nodes, 4000U);
  tree.hold_background_rebuilds_for_testing(true);
  const Aabb3f big{Point::Constant(-1.0F), Point(8.0F, 11.0F, 11.0F)};
  ASSERT_EQ(tree.delete_box(big), oracle.delete_box(big));
  ASSERT_TRUE(tree.rebuild_in_progress());
  EXPECT_EQ(tree.stats().touched_nodes, 4000U) << "a pending rebuild holds no pool nodes";
  tree.sync_rebuild();
  EXPECT_EQ(tree.stats().touched_nodes, 4000U);
  expect_invariants(tree, "after swap");
  expect_same_content(tree, oracle, "after swap");

  // A sliding window (the odometry's moving local map): insert ahead, delete behind.
  constexpr std::size_t kBatch = 50;
  std::size_t max_size = 4000;  // the build's tree
  std::vector<Point> batch;
  for (int step = 0; step < 400; ++step) {
    const std::string where = "step " + std::to_string(step);
    const float x0 = 0.05F * static_cast<float>(step);
    batch.clear();
    for (std::size_t i = 0; i < kBatch; ++i) {
      batch.push_back(random_point(rng, 10.0F) + Point(x0, 0.0F, 0.0F));
    }
    tree.add_points(batch, false);
    for (const Point& p : batch) {
      oracle.insert(p);
    }
    max_size = std::max(max_size, tree.size());
    const Aabb3f behind{Point::Constant(-1e3F), Point(x0 - 2.0F, 1e3F, 1e3F)};
    ASSERT_EQ(tree.delete_box(behind), oracle.delete_box(behind)) << where;
    max_size = std::max(max_size, tree.size());
    ASSERT_LE(tree.stats().touched_nodes, max_size + kBatch) << where;
  }
  tree.sync_rebuild();
  const IkdTreeStats s = tree.stats();
  EXPECT_GE(s.rebuilds_background, 2U);
  EXPECT_GE(s.touched_nodes, tree.size());
  EXPECT_LE(s.touched_nodes, max_size + kBatch);
  EXPECT_GT(max_size, 4000U) << "the window outgrows the first build";
  expect_invariants(tree, "end");
  expect_same_content(tree, oracle, "end");
}

TEST(IkdTreeTest, PoolReusesNodesInSteadyState) {
  IkdTreeConfig cfg;
  cfg.background_rebuild = false;
  IkdTree tree = make_tree(cfg);
  std::mt19937 rng(31);
  std::vector<Point> slab;
  std::size_t pool_after_warmup = 0;
  for (int cycle = 0; cycle < 30; ++cycle) {
    // Slide a window: drop everything, insert a fresh slab of the same size.
    tree.delete_box({Point::Constant(-1e9F), Point::Constant(1e9F)});
    slab.clear();
    for (int i = 0; i < 3000; ++i) {
      slab.push_back(random_point(rng, 10.0F));
    }
    tree.add_points(slab, false);
    if (cycle == 5) {
      pool_after_warmup = tree.stats().pool_nodes;
    }
  }
  expect_invariants(tree, "end");
  EXPECT_EQ(tree.valid_size(), 3000U);
  EXPECT_EQ(tree.stats().pool_nodes, pool_after_warmup);
}

// A reservation is one chunk: the pool holds exactly that many nodes until the tree outgrows it
// (inserts, deletes and rebuilds below it reuse them), then grows by whole chunks; the content
// stays that of the oracle throughout.
TEST(IkdTreeTest, ReservedPoolHoldsTheMapWithoutGrowing) {
  // Above the 18000 nodes inserted.
  constexpr std::size_t kReserve = 40000;
  for (const bool background : {false, true}) {
    IkdTreeConfig cfg;
    cfg.reserve_nodes = kReserve;
    cfg.background_rebuild = background;
    cfg.background_rebuild_min_size = 500;
    IkdTree tree = make_tree(cfg);
    const std::string where = background ? "background rebuilds" : "in-place rebuilds";
    EXPECT_EQ(tree.stats().pool_nodes, kReserve) << where;
    std::mt19937 rng(53);
    Oracle oracle;
    for (int cycle = 0; cycle < 12; ++cycle) {
      std::vector<Point> batch;
      for (int i = 0; i < 1500; ++i) {
        batch.push_back(random_point(rng, 20.0F));
      }
      tree.add_points(batch, false);
      for (const Point& p : batch) {
        oracle.insert(p);
      }
      const Point lo = random_point(rng, 20.0F);
      const Aabb3f box{lo, lo + Point::Constant(6.0F)};
      ASSERT_EQ(tree.delete_box(box), oracle.delete_box(box)) << where;
    }
    tree.sync_rebuild();
    expect_invariants(tree, where);
    expect_same_content(tree, oracle, where);
    ASSERT_LE(tree.size(), kReserve) << where;
    EXPECT_EQ(tree.stats().pool_nodes, kReserve) << where;
    // Outgrow the reservation: whole chunks are added.
    std::vector<Point> more;
    for (std::size_t i = 0; i < kReserve; ++i) {
      more.push_back(random_point(rng, 20.0F));
    }
    tree.add_points(more, false);
    for (const Point& p : more) {
      oracle.insert(p);
    }
    tree.sync_rebuild();
    expect_invariants(tree, where);
    expect_same_content(tree, oracle, where);
    const std::size_t pool = tree.stats().pool_nodes;
    EXPECT_GT(pool, kReserve) << where;
    EXPECT_EQ((pool - kReserve) % 8192U, 0U) << where;
  }
}

TEST(IkdTreeTest, MovedTreeKeepsWorking) {
  std::mt19937 rng(41);
  std::vector<Point> pts;
  for (int i = 0; i < 3000; ++i) {
    pts.push_back(random_point(rng, 5.0F));
  }
  IkdTreeConfig cfg;
  cfg.background_rebuild_min_size = 100;
  IkdTree a = make_tree(cfg);
  a.build(pts);
  a.delete_box({Point::Constant(-1.0F), Point(3.0F, 6.0F, 6.0F)});
  IkdTree b = std::move(a);
  b.add_points(pts, false);
  b.sync_rebuild();
  expect_invariants(b, "moved");
  Oracle oracle;
  b.flatten(oracle.pts);
  expect_knn_matches(b, oracle, Point::Constant(2.5F), 8, 1.0F, "moved");
}

// A rebuild replaces a subtree by the tree build() makes of its valid points taken in pre-order
// (the order flatten() lists them in), whichever way it collects them: points on a coarse grid
// share coordinates, so a rebuild from any other order would split the ties differently and
// give another tree. Deleting most of the map (the delete box also marks whole subtrees deleted,
// lazily) makes the root violate alpha_del, so the whole tree is rebuilt, in place or in the
// background; only subtrees of min_check_size nodes are checked, so no smaller one is rebuilt
// first.
TEST(IkdTreeRebuildTest, RebuildEqualsABuildOfThePreorderPoints) {
  for (const bool background : {false, true}) {
    const std::string where = background ? "background rebuild" : "in-place rebuild";
    IkdTreeConfig cfg;
    cfg.background_rebuild = background;
    cfg.background_rebuild_min_size = 1000;
    cfg.min_check_size = 2500;
    IkdTree tree = make_tree(cfg);
    std::mt19937 rng(101);
    std::uniform_int_distribution<int> cell(0, 7);
    std::vector<Point> pts;
    for (int i = 0; i < 3000; ++i) {
      pts.emplace_back(static_cast<float>(cell(rng)), static_cast<float>(cell(rng)),
                       static_cast<float>(cell(rng)));
    }
    tree.build(pts);
    // Unbalance the tree first (inserts with their in-place rebuilds), so that the rebuilt tree
    // is not simply the build's again.
    std::vector<Point> more;
    for (int i = 0; i < 600; ++i) {
      more.emplace_back(static_cast<float>(cell(rng) % 3), static_cast<float>(cell(rng)),
                        static_cast<float>(cell(rng)));
    }
    tree.add_points(more, false);
    tree.sync_rebuild();
    std::vector<Point> before;
    tree.flatten(before);
    const Aabb3f box{Point(-1.0F, -1.0F, -1.0F), Point(4.5F, 8.0F, 8.0F)};
    std::vector<Point> survivors;
    for (const Point& p : before) {
      if (!box.contains(p)) {
        survivors.push_back(p);
      }
    }
    const std::size_t rebuilds_before =
        tree.stats().rebuilds_in_place + tree.stats().rebuilds_background;
    tree.hold_background_rebuilds_for_testing(true);
    ASSERT_EQ(tree.delete_box(box), before.size() - survivors.size()) << where;
    ASSERT_EQ(tree.rebuild_in_progress(), background) << where;
    tree.sync_rebuild();
    const IkdTreeStats s = tree.stats();
    ASSERT_EQ(s.rebuilds_in_place + s.rebuilds_background, rebuilds_before + 1) << where;
    ASSERT_EQ(s.deleted_points, 0U) << where << ": the root was not the subtree rebuilt";
    expect_invariants(tree, where);

    IkdTreeConfig ref_cfg;
    ref_cfg.background_rebuild = false;
    IkdTree reference = make_tree(ref_cfg);
    reference.build(survivors);
    std::vector<Point> got;
    std::vector<Point> want;
    tree.flatten(got);
    reference.flatten(want);
    ASSERT_EQ(got.size(), want.size()) << where;
    EXPECT_TRUE(got == want) << where << ": the rebuilt tree differs from a build of its points";
  }
}

// The swap links the rebuilt points into the nodes the old subtree holds at that moment, known
// from its nodes at the start plus the ones that joined it (inserts) or left it (its small
// subtrees rebuilt in place, their deleted nodes released and reused elsewhere) meanwhile. The
// old subtree here is one eighth of a long map (x in [0, 10) of [0, 80)); it is changed heavily
// during the rebuild, inside and outside, on a pool of several chunks. Every query is checked
// against the oracle during and after the rebuild, the structure throughout, and the pool's
// high-water mark at the end (a node lost or used twice would break one of them).
TEST(IkdTreeRebuildTest, SubtreeChangedDuringABackgroundRebuildIsSwappedExactly) {
  IkdTreeConfig cfg;
  cfg.background_rebuild = true;
  cfg.background_rebuild_min_size = 1500;
  cfg.downsample_side_m = 0.4F;
  IkdTree tree = make_tree(cfg);
  Oracle oracle;
  std::mt19937 rng(202);
  std::uniform_real_distribution<float> ux(0.0F, 80.0F);
  std::uniform_real_distribution<float> uyz(0.0F, 10.0F);
  for (int i = 0; i < 16000; ++i) {
    oracle.insert(Point(ux(rng), uyz(rng), uyz(rng)));
  }
  tree.build(oracle.pts);
  ASSERT_GT(tree.stats().pool_nodes, 8192U) << "the pool must span several chunks";
  tree.hold_background_rebuilds_for_testing(true);
  // 60 % of x < 10 deleted: that eighth violates alpha_del, its ancestors do not.
  for (int k = 0; k < 6; ++k) {
    const float x0 = 10.0F * static_cast<float>(k) / 6.0F;
    const Aabb3f slab{Point(x0, -1.0F, -1.0F), Point(x0 + 1.0F, 11.0F, 11.0F)};
    ASSERT_EQ(tree.delete_box(slab), oracle.delete_box(slab));
  }
  ASSERT_TRUE(tree.rebuild_in_progress());
  ASSERT_LT(tree.stats().deleted_points, 16000U / 10U) << "the rebuilt subtree is not an eighth";
  const IkdTreeStats at_start = tree.stats();

  std::size_t max_size = tree.size();
  std::size_t max_batch = 0;
  std::vector<Point> batch;
  std::uniform_real_distribution<float> unit(0.0F, 1.0F);
  for (int round = 0; round < 40; ++round) {
    const std::string where = "round " + std::to_string(round);
    // Clustered inserts unbalance small subtrees (rebuilt in place), inside and outside; the
    // second half inserts outside only and deletes more inside, so that the old subtree ends
    // with fewer nodes than the rebuild has points (the swap takes nodes from the pool too).
    const bool shrink = round >= 20;
    batch.clear();
    for (const float x_lo :
         {shrink ? 10.0F + 70.0F * unit(rng) : 0.0F, 10.0F + 70.0F * unit(rng)}) {
      const Point centre(x_lo + 10.0F * unit(rng), uyz(rng), uyz(rng));
      for (int i = 0; i < 60; ++i) {
        batch.push_back(centre + Point(unit(rng), unit(rng), unit(rng)));
      }
    }
    const bool downsample = round % 3 == 0;
    const std::size_t want = oracle.add_points(batch, downsample, cfg.downsample_side_m);
    ASSERT_EQ(tree.add_points(batch, downsample), want) << where;
    max_size = std::max(max_size, tree.size());
    max_batch = std::max(max_batch, batch.size());
    // Small boxes delete whole small subtrees (rebuilt in place to nothing, their nodes released).
    for (const float x_lo : {0.0F, 10.0F + 70.0F * unit(rng)}) {
      const Point lo(x_lo + 9.0F * unit(rng), 8.0F * unit(rng), 8.0F * unit(rng));
      const float grow = shrink && x_lo == 0.0F ? 2.0F : 1.0F;
      const Aabb3f box{lo, lo + grow * Point(1.0F, 2.0F, 2.0F)};
      ASSERT_EQ(tree.delete_box(box), oracle.delete_box(box)) << where;
    }
    batch.clear();
    for (int i = 0; i < 8; ++i) {
      batch.push_back(oracle.pts[static_cast<std::size_t>(unit(rng) * 0.999F *
                                                          static_cast<float>(oracle.pts.size()))]);
    }
    std::size_t want_deleted = 0;
    for (const Point& p : batch) {
      want_deleted += oracle.delete_point(p);
    }
    ASSERT_EQ(tree.delete_points(batch), want_deleted) << where;
    for (int q = 0; q < 8; ++q) {
      const Point query(q % 2 == 0 ? 10.0F * unit(rng) : ux(rng), uyz(rng), uyz(rng));
      expect_knn_matches(tree, oracle, query, 6, 3.0F, where);
    }
    ASSERT_TRUE(tree.rebuild_in_progress()) << where;
    ASSERT_EQ(tree.valid_size(), oracle.pts.size()) << where;
    if (round % 5 == 4) {
      expect_invariants(tree, where);
    }
  }
  EXPECT_GT(tree.stats().rebuilds_in_place, at_start.rebuilds_in_place + 20U)
      << "the sequence must rebuild subtrees in place during the background rebuild";
  tree.sync_rebuild();
  const IkdTreeStats s = tree.stats();
  EXPECT_EQ(s.rebuilds_background, at_start.rebuilds_background + 1U);
  EXPECT_GT(s.replayed_ops, at_start.replayed_ops);
  expect_invariants(tree, "after swap");
  expect_same_content(tree, oracle, "after swap");
  // The replay re-inserts the logged points into the rebuilt subtree before the replayed deletes
  // let rebuilds drop them again, so the tree may briefly outgrow its earlier sizes by up to the
  // replayed operations (as before this change); a second copy of the old subtree (the 3000 or so
  // points of the rebuild) would exceed that.
  const std::size_t replayed = s.replayed_ops - at_start.replayed_ops;
  EXPECT_LT(replayed, 2000U);
  EXPECT_LE(s.touched_nodes, max_size + max_batch + replayed);
  for (int q = 0; q < 60; ++q) {
    expect_knn_matches(tree, oracle, Point(ux(rng), uyz(rng), uyz(rng)), 6, 3.0F, "after swap");
  }
  // The released nodes are fit for reuse: more writes and rebuilds after the swap.
  for (int round = 0; round < 10; ++round) {
    batch.clear();
    for (int i = 0; i < 200; ++i) {
      batch.push_back(Point(ux(rng), uyz(rng), uyz(rng)));
    }
    tree.add_points(batch, false);
    for (const Point& p : batch) {
      oracle.insert(p);
    }
    const Point lo(ux(rng), 0.0F, 0.0F);
    const Aabb3f box{lo, lo + Point(4.0F, 10.0F, 10.0F)};
    ASSERT_EQ(tree.delete_box(box), oracle.delete_box(box)) << "after swap, round " << round;
  }
  tree.sync_rebuild();
  expect_invariants(tree, "end");
  expect_same_content(tree, oracle, "end");
}

}  // namespace
}  // namespace liod
