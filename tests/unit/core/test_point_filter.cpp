// Range filter and voxel-grid downsampling against brute-force oracles.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "liod/core/point_filter.hpp"

namespace liod {
namespace {

std::vector<LidarPoint> random_points(std::size_t n, double extent, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(static_cast<float>(-extent), static_cast<float>(extent));
  std::vector<LidarPoint> pts(n);
  for (std::size_t i = 0; i < n; ++i) {
    pts[i].x = u(rng);
    pts[i].y = u(rng);
    pts[i].z = u(rng);
    pts[i].intensity = static_cast<float>(i % 256);
    pts[i].offset_ns = static_cast<std::uint32_t>(i * 100);
    pts[i].ring = static_cast<std::uint16_t>(i % 64);
  }
  return pts;
}

TEST(RangeFilter, BlindMaxRangeDecimationAndNonFinite) {
  std::vector<LidarPoint> pts = random_points(10000, 30.0, 1);
  pts[5].x = std::nanf("");
  pts[6].y = INFINITY;
  PreprocessConfig cfg;
  cfg.blind = 2.0;
  cfg.max_range = 25.0;
  cfg.point_filter_num = 3;
  std::vector<LidarPoint> out;
  const std::size_t rejected = range_filter(pts, cfg, out);
  std::vector<LidarPoint> expected;
  std::size_t exp_rejected = 0;
  int k = 0;
  for (const LidarPoint& p : pts) {
    const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    if (!std::isfinite(r) || r < 2.0 || r > 25.0) {
      ++exp_rejected;
      continue;
    }
    if (k++ % 3 == 0) expected.push_back(p);
  }
  EXPECT_EQ(rejected, exp_rejected);
  ASSERT_EQ(out.size(), expected.size());
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].offset_ns, expected[i].offset_ns);
  EXPECT_GT(exp_rejected, 1000U);
}

// point_filter_num 0: the step follows the sweep's size, so one default fits every sensor.
TEST(RangeFilter, DecimationFromTargetPointsFitsEverySensor) {
  PreprocessConfig cfg;
  ASSERT_EQ(cfg.point_filter_num, 0);
  ASSERT_EQ(cfg.target_points, 32000);
  EXPECT_EQ(decimation_step(cfg, 64 * 1024), 2);   // OS1-64 1024x10
  EXPECT_EQ(decimation_step(cfg, 128 * 2048), 8);  // OS1-128 2048x10
  EXPECT_EQ(decimation_step(cfg, 32 * 1024), 1);   // OS1-32 1024x10
  EXPECT_EQ(decimation_step(cfg, 28800), 1);       // VLP-16 at 10 Hz
  EXPECT_EQ(decimation_step(cfg, 0), 1);           // empty sweep
  cfg.point_filter_num = 5;                        // an explicit step wins
  EXPECT_EQ(decimation_step(cfg, 128 * 2048), 5);
  // The filter applies it: an OS1-128-sized sweep, all in range, keeps every 8th point.
  cfg.point_filter_num = 0;
  cfg.blind = 0.0;
  cfg.max_range = 1000.0;
  const std::vector<LidarPoint> pts = random_points(128 * 2048, 30.0, 2);
  std::vector<LidarPoint> out;
  EXPECT_EQ(range_filter(pts, cfg, out), 0U);
  ASSERT_EQ(out.size(), (pts.size() + 7) / 8);
  for (std::size_t i = 0; i < out.size(); ++i) {
    ASSERT_EQ(out[i].offset_ns, pts[8 * i].offset_ns) << i;
  }
}

TEST(VoxelFilter, MatchesBruteForceCentroids) {
  VoxelFilter filter;
  for (const double voxel : {0.1, 0.5, 1.3}) {
    // Points around a far-away origin too, to exercise negative and large cell indices.
    for (const double shift : {0.0, -3000.0}) {
      std::vector<LidarPoint> pts = random_points(20000, 10.0, 7);
      for (LidarPoint& p : pts) p.x += static_cast<float>(shift);
      std::vector<LidarPoint> out;
      filter.filter(pts, voxel, out);
      // Oracle: std::map by integer cell.
      std::map<std::tuple<long, long, long>, std::vector<std::size_t>> cells;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        cells[{static_cast<long>(std::floor(pts[i].x / voxel)),
               static_cast<long>(std::floor(pts[i].y / voxel)),
               static_cast<long>(std::floor(pts[i].z / voxel))}]
            .push_back(i);
      }
      ASSERT_EQ(out.size(), cells.size()) << "voxel " << voxel;
      std::map<std::uint32_t, const LidarPoint*> by_first;  // offset_ns identifies the first point
      for (const LidarPoint& q : out) by_first[q.offset_ns] = &q;
      for (const auto& [cell, idx] : cells) {
        const LidarPoint& first = pts[idx.front()];
        ASSERT_TRUE(by_first.contains(first.offset_ns));
        const LidarPoint& q = *by_first[first.offset_ns];
        double sx = 0, sy = 0, sz = 0;
        for (std::size_t i : idx) {
          sx += pts[i].x;
          sy += pts[i].y;
          sz += pts[i].z;
        }
        const double n = static_cast<double>(idx.size());
        EXPECT_NEAR(q.x, sx / n, 1e-3);
        EXPECT_NEAR(q.y, sy / n, 1e-5 * 10);
        EXPECT_NEAR(q.z, sz / n, 1e-5 * 10);
        EXPECT_EQ(q.ring, first.ring);
      }
    }
  }
}

TEST(VoxelFilter, ReusesBuffersAndHandlesEdgeCases) {
  VoxelFilter filter;
  std::vector<LidarPoint> out;
  filter.filter({}, 0.5, out);
  EXPECT_TRUE(out.empty());
  std::vector<LidarPoint> pts = random_points(100, 1.0, 3);
  filter.filter(pts, 0.0, out);  // voxel 0: unchanged
  EXPECT_EQ(out.size(), pts.size());
  std::vector<LidarPoint> shifted = pts;
  for (LidarPoint& p : shifted) {
    p.x += 10.0F;
    p.y += 10.0F;
    p.z += 10.0F;
  }
  filter.filter(shifted, 100.0, out);  // all in the cell [0, 100)^3
  EXPECT_EQ(out.size(), 1U);
  // Same input twice -> identical output (determinism, scratch state fully reset).
  std::vector<LidarPoint> big = random_points(5000, 5.0, 4);
  std::vector<LidarPoint> a;
  std::vector<LidarPoint> b;
  filter.filter(big, 0.3, a);
  filter.filter(pts, 0.3, b);
  filter.filter(big, 0.3, b);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, b[i].x);
    EXPECT_EQ(a[i].offset_ns, b[i].offset_ns);
  }
}

}  // namespace
}  // namespace liod
