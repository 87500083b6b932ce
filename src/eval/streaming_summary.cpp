#include "liod/eval/streaming_summary.hpp"

#include <algorithm>
#include <cmath>

namespace liod::eval {
namespace {

/// Log bins between kLowest and kHighest (the underflow and overflow bins come on top).
std::size_t log_bins() {
  return static_cast<std::size_t>(
      std::ceil(std::log(StreamingSummary::kHighest / StreamingSummary::kLowest) /
                std::log(StreamingSummary::kBinRatio)));
}

}  // namespace

StreamingSummary::StreamingSummary() : exact_(kExactSamples, 0.0), bins_(log_bins() + 2, 0) {}

std::size_t StreamingSummary::bin_of(double value) const {
  if (!(value >= kLowest)) return 0;
  if (value > kHighest) return bins_.size() - 1;
  const auto i = static_cast<std::size_t>(std::log(value / kLowest) / std::log(kBinRatio));
  return std::min(i, bins_.size() - 3) + 1;
}

double StreamingSummary::bin_value(std::size_t bin) const {
  if (bin == 0) return min_;
  if (bin == bins_.size() - 1) return max_;
  // The geometric centre of [kLowest r^(bin-1), kLowest r^bin).
  const double centre = kLowest * std::pow(kBinRatio, static_cast<double>(bin - 1) + 0.5);
  return std::clamp(centre, min_, max_);
}

void StreamingSummary::add(double value) {
  if (!std::isfinite(value)) {
    ++non_finite_;
    return;
  }
  if (count_ < kExactSamples) exact_[count_] = value;
  ++bins_[bin_of(value)];
  min_ = count_ == 0 ? value : std::min(min_, value);
  max_ = count_ == 0 ? value : std::max(max_, value);
  sum_ += value;
  ++count_;
}

double StreamingSummary::mean() const {
  return count_ > 0 ? sum_ / static_cast<double>(count_) : 0.0;
}
double StreamingSummary::min() const {
  return min_;
}
double StreamingSummary::max() const {
  return max_;
}

double StreamingSummary::percentile(double q) const {
  if (count_ == 0) return 0.0;
  q = std::clamp(std::isfinite(q) ? q : 0.0, 0.0, 1.0);
  if (exact()) {
    const auto first = exact_.begin();
    std::sort(first, first + static_cast<std::ptrdiff_t>(count_));
    const double idx = q * static_cast<double>(count_ - 1);
    const auto lo = static_cast<std::size_t>(std::floor(idx));
    const std::size_t hi = std::min(lo + 1, count_ - 1);
    return exact_[lo] + (idx - static_cast<double>(lo)) * (exact_[hi] - exact_[lo]);
  }
  // Nearest rank: the ceil(q n)-th smallest sample (at least the first).
  const auto rank = std::max<std::uint64_t>(
      1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))));
  if (rank == 1) return min_;  // the extremes are known exactly
  if (rank >= count_) return max_;
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (seen >= rank) return bin_value(b);
  }
  return max_;
}

}  // namespace liod::eval
