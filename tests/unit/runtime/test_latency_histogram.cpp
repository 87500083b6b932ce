// LatencyHistogram against the nearest-rank percentile of the sorted samples (brute force).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "liod/runtime/latency_histogram.hpp"

namespace {

using liod::runtime::LatencyHistogram;

std::int64_t nearest_rank(std::vector<std::int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

TEST(LatencyHistogram, EmptyReportsZero) {
  const LatencyHistogram h;
  EXPECT_EQ(h.count(), 0U);
  EXPECT_EQ(h.percentile_ns(0.5), 0);
  EXPECT_EQ(h.max_ns(), 0);
}

TEST(LatencyHistogram, PercentilesWithinOneBinOfTheSortedSamples) {
  std::mt19937_64 rng(7);
  // Log-normal around 2 ms with a heavy tail, as scan latencies look.
  std::lognormal_distribution<double> dist(std::log(2e6), 0.6);
  for (int round = 0; round < 5; ++round) {
    LatencyHistogram h;
    std::vector<std::int64_t> v;
    const int n = 500 + round * 1733;
    for (int i = 0; i < n; ++i) {
      const auto x = static_cast<std::int64_t>(dist(rng));
      v.push_back(x);
      h.add(x);
    }
    ASSERT_EQ(h.count(), v.size());
    EXPECT_EQ(h.max_ns(), *std::max_element(v.begin(), v.end()));
    for (const double q : {0.01, 0.5, 0.9, 0.99, 0.999, 1.0}) {
      const std::int64_t exact = nearest_rank(v, q);
      const std::int64_t got = h.percentile_ns(q);
      // The bin's upper edge: never below the exact value, at most one bin above it.
      EXPECT_GE(got, exact) << "q " << q << " n " << n;
      EXPECT_LE(got, exact + LatencyHistogram::kBinNs) << "q " << q << " n " << n;
    }
  }
}

TEST(LatencyHistogram, BeyondTheRangeReportsTheMaximumAndNegativesAreCountedApart) {
  LatencyHistogram h;
  h.add(1'000);
  h.add(250'000'000);  // 250 ms: overflow bin
  h.add(-5);           // clock stepped between the stamps
  EXPECT_EQ(h.count(), 2U);
  EXPECT_EQ(h.negative(), 1U);
  EXPECT_EQ(h.percentile_ns(0.5), LatencyHistogram::kBinNs);
  EXPECT_EQ(h.percentile_ns(1.0), 250'000'000);
}

}  // namespace
