#pragma once
/// @file streaming_summary.hpp
/// Summary statistics of a stream of samples (per-scan times, point counts) in memory fixed at
/// construction, so that a tool reporting them over an hours-long recording does not grow with it
/// (liod-replay's peak RSS is meant to show the estimator's memory, not its own bookkeeping).
///
/// count, mean, min and max are exact. Percentiles are exact (linear interpolation between the
/// order statistics, as numpy's default) while at most kExactSamples samples were added; beyond
/// that they come from a log-spaced histogram: bins of relative width kBinRatio - 1 (0.5 %) over
/// [kLowest, kHighest], so a reported percentile is within half a bin (0.25 %) of the sample of
/// that rank, clamped to [min, max]; the first and last rank are the exact min and max. Samples
/// below kLowest (zero, negatives) share one bin reported as the smallest sample, samples above
/// kHighest one reported as the largest. Non-finite samples are only counted (non_finite()).
///
/// Thread-safety: none; one thread adds and reads.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace liod::eval {

class StreamingSummary {
 public:
  static constexpr std::size_t kExactSamples = 1024;
  static constexpr double kLowest = 1e-6;
  static constexpr double kHighest = 1e12;
  static constexpr double kBinRatio = 1.005;

  /// Allocates (and touches) all of its memory: 8 KiB of exact samples and 33 KiB of bins.
  StreamingSummary();

  /// O(1), never allocates.
  void add(double value);

  [[nodiscard]] std::size_t count() const { return count_; }
  [[nodiscard]] std::size_t non_finite() const { return non_finite_; }
  /// 0 when empty.
  [[nodiscard]] double mean() const;
  [[nodiscard]] double min() const;
  [[nodiscard]] double max() const;
  /// The q-quantile, 0 <= q <= 1 (clamped); 0 when empty. See the file comment for its accuracy.
  [[nodiscard]] double percentile(double q) const;
  /// Whether percentile() is still exact (count() <= kExactSamples).
  [[nodiscard]] bool exact() const { return count_ <= kExactSamples; }

 private:
  [[nodiscard]] std::size_t bin_of(double value) const;
  [[nodiscard]] double bin_value(std::size_t bin) const;

  /// The first kExactSamples samples (a multiset: percentile() sorts it in place).
  mutable std::vector<double> exact_;
  /// [underflow, log bins..., overflow]; 32-bit counts (4e9 samples: 13 years at 10 Hz).
  std::vector<std::uint32_t> bins_;
  std::size_t count_ = 0;
  std::size_t non_finite_ = 0;
  double sum_ = 0.0;
  double min_ = 0.0;
  double max_ = 0.0;
};

}  // namespace liod::eval
