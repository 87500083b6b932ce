#pragma once
/// @file latency_histogram.hpp
/// A fixed-bin latency histogram for the daemon's live statistics (scan and IMU-rate latency):
/// 10 us bins from 0 to 100 ms plus one overflow bin, so percentiles carry at most one bin
/// (10 us) of quantisation error below 100 ms; the exact maximum is kept too. No allocation
/// after construction, O(1) per sample.
///
/// Thread-safety: add() from one writer thread; count(), percentile_ns(), max_ns() from any
/// thread (relaxed atomics: a reader sees each bin's own latest value, not a consistent
/// snapshot across bins, which is what statistics read while the writer runs can expect).

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace liod::runtime {

class LatencyHistogram {
 public:
  static constexpr std::int64_t kBinNs = 10'000;  ///< bin width [ns] (10 us)
  static constexpr std::size_t kBins = 10'000;    ///< 0 .. 100 ms
  static constexpr std::int64_t kRangeNs = kBinNs * std::int64_t{kBins};  ///< 100 ms

  LatencyHistogram() : bins_(std::make_unique<Bins>()) {
    for (auto& b : *bins_) b.store(0, std::memory_order_relaxed);
  }

  /// Writer thread. Negative latencies (a clock step between the two stamps) are counted in
  /// `negative()` and not binned.
  void add(std::int64_t latency_ns) noexcept {
    if (latency_ns < 0) {
      bump(negative_);
      return;
    }
    const std::size_t i =
        latency_ns >= kRangeNs ? kBins : static_cast<std::size_t>(latency_ns / kBinNs);
    bump((*bins_)[i]);
    bump(count_);
    if (latency_ns > max_.load(std::memory_order_relaxed)) {
      max_.store(latency_ns, std::memory_order_relaxed);
    }
  }

  [[nodiscard]] std::uint64_t count() const noexcept {
    return count_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t negative() const noexcept {
    return negative_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::int64_t max_ns() const noexcept {
    return max_.load(std::memory_order_relaxed);
  }

  /// The q-quantile (0 < q <= 1) as the upper edge of the bin that holds the ceil(q * n)-th
  /// smallest sample (nearest-rank definition), capped at the exact maximum; 0 when empty.
  /// Samples beyond the range report the maximum.
  [[nodiscard]] std::int64_t percentile_ns(double q) const noexcept {
    const std::uint64_t n = count();
    if (n == 0) return 0;
    const double clamped = std::clamp(q, 0.0, 1.0);
    auto rank = static_cast<std::uint64_t>(std::ceil(clamped * static_cast<double>(n)));
    rank = std::clamp<std::uint64_t>(rank, 1, n);
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += (*bins_)[i].load(std::memory_order_relaxed);
      if (seen >= rank) {
        return std::min(static_cast<std::int64_t>(i + 1) * kBinNs, max_ns());
      }
    }
    return max_ns();
  }

 private:
  using Bins = std::array<std::atomic<std::uint64_t>, kBins + 1>;
  static void bump(std::atomic<std::uint64_t>& a) noexcept {
    a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  std::unique_ptr<Bins> bins_;
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::uint64_t> negative_{0};
  std::atomic<std::int64_t> max_{0};
};

}  // namespace liod::runtime
