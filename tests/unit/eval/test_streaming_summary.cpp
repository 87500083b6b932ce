// StreamingSummary against brute force on the whole sample set: exact statistics while the exact
// buffer holds every sample, the histogram's documented accuracy beyond it, the edge bins, and no
// allocation per sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "liod/eval/streaming_summary.hpp"
#include "unit/runtime/alloc_counter.hpp"

namespace {

using liod::eval::StreamingSummary;

/// numpy's default percentile: linear between the order statistics.
double interpolated(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double idx = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(idx);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

/// The ceil(q n)-th smallest sample.
double nearest_rank(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto rank = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))));
  return v[rank - 1];
}

std::vector<double> lognormal(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::lognormal_distribution<double> d(std::log(8.0), 0.4);  // per-scan times around 8 ms
  std::vector<double> v(n);
  for (double& x : v) x = d(rng);
  return v;
}

TEST(StreamingSummary, EmptyReportsZeros) {
  const StreamingSummary s;
  EXPECT_EQ(s.count(), 0U);
  EXPECT_EQ(s.mean(), 0.0);
  EXPECT_EQ(s.percentile(0.5), 0.0);
}

TEST(StreamingSummary, ExactWhileTheBufferHoldsEverySample) {
  const std::vector<double> v = lognormal(StreamingSummary::kExactSamples, 1);
  StreamingSummary s;
  for (double x : v) s.add(x);
  ASSERT_TRUE(s.exact());
  for (double q : {0.0, 0.01, 0.5, 0.95, 0.99, 1.0}) {
    EXPECT_DOUBLE_EQ(s.percentile(q), interpolated(v, q)) << q;
  }
  EXPECT_DOUBLE_EQ(s.min(), *std::min_element(v.begin(), v.end()));
  EXPECT_DOUBLE_EQ(s.max(), *std::max_element(v.begin(), v.end()));
  EXPECT_NEAR(s.mean(), std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()),
              1e-12);
}

TEST(StreamingSummary, HistogramPercentilesWithinHalfABinBeyondTheBuffer) {
  const std::vector<double> v = lognormal(100000, 2);
  StreamingSummary s;
  for (double x : v) s.add(x);
  ASSERT_FALSE(s.exact());
  EXPECT_EQ(s.count(), v.size());
  const double half_bin = std::sqrt(StreamingSummary::kBinRatio) - 1.0;  // 0.25 %
  for (double q : {0.01, 0.25, 0.5, 0.95, 0.99, 0.999}) {
    const double want = nearest_rank(v, q);
    EXPECT_NEAR(s.percentile(q), want, want * half_bin * 1.0001) << q;
  }
  EXPECT_DOUBLE_EQ(s.percentile(1.0), *std::max_element(v.begin(), v.end()));
  EXPECT_DOUBLE_EQ(s.min(), *std::min_element(v.begin(), v.end()));
  EXPECT_NEAR(s.mean(), std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()),
              1e-9);
}

TEST(StreamingSummary, EdgeBinsReportTheExtremes) {
  StreamingSummary s;
  // Below the log range (zero, a negative) and above it, beyond the exact buffer.
  for (std::size_t i = 0; i < StreamingSummary::kExactSamples; ++i) s.add(i % 2 == 0 ? 0.0 : -3.0);
  for (std::size_t i = 0; i < StreamingSummary::kExactSamples; ++i) s.add(5e12);
  ASSERT_FALSE(s.exact());
  EXPECT_EQ(s.percentile(0.1), -3.0);
  EXPECT_EQ(s.percentile(0.9), 5e12);
  EXPECT_EQ(s.min(), -3.0);
  EXPECT_EQ(s.max(), 5e12);
}

TEST(StreamingSummary, NonFiniteSamplesAreCountedNotSummarised) {
  StreamingSummary s;
  s.add(2.0);
  s.add(std::numeric_limits<double>::quiet_NaN());
  s.add(std::numeric_limits<double>::infinity());
  s.add(4.0);
  EXPECT_EQ(s.count(), 2U);
  EXPECT_EQ(s.non_finite(), 2U);
  EXPECT_DOUBLE_EQ(s.mean(), 3.0);
  EXPECT_DOUBLE_EQ(s.percentile(0.5), 3.0);
  EXPECT_EQ(s.percentile(std::numeric_limits<double>::quiet_NaN()), 2.0);  // q clamped to 0
}

TEST(StreamingSummary, AddsAndReadsWithoutAllocating) {
  if (!liod::test_support::kAllocCountingEnabled) GTEST_SKIP() << "allocation counting off";
  const std::vector<double> v = lognormal(3 * StreamingSummary::kExactSamples, 3);
  StreamingSummary s;
  liod::test_support::AllocCountScope scope;
  double sink = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    s.add(v[i]);
    if (i % 1000 == 0) sink += s.percentile(0.99);  // exact and histogram paths both
  }
  const auto counts = scope.stop();
  EXPECT_EQ(counts.allocations, 0U);
  EXPECT_GT(sink, 0.0);
}

}  // namespace
