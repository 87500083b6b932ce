#include "liod/core/imu_rate_poses.hpp"

#include <algorithm>

namespace liod {

ImuRatePoses::ImuRatePoses(const ImuRatePosesConfig& config) : config_(config) {
  config_.max_samples = std::max<std::size_t>(config_.max_samples, 2);
  samples_.reserve(config_.max_samples);
}

void ImuRatePoses::on_update(const NavState& state, const Mat24& covariance) {
  base_ = state;
  covariance_ = covariance;
  have_base_ = true;
  // Keep the last sample at or before the base (the reading over its first interval) and every
  // later one.
  std::size_t first = 0;
  while (first + 1 < samples_.size() && samples_[first + 1].stamp_ns <= base_.stamp_ns) ++first;
  samples_.erase(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(first));
}

void ImuRatePoses::on_reset() {
  have_base_ = false;
  samples_.clear();
}

bool ImuRatePoses::on_sample(const ImuSample& sample, NavState& out) {
  const StampNs t = sample.stamp_ns;
  if (last_stamp_ns_ != 0 && (t - last_stamp_ns_ > config_.imu_gap_ns || t <= last_stamp_ns_)) {
    on_reset();
  }
  last_stamp_ns_ = t;
  if (samples_.size() >= config_.max_samples) {
    // No update for long: the base is stale; keep the newer half for the next one.
    ++overflows_;
    have_base_ = false;
    samples_.erase(samples_.begin(),
                   samples_.begin() + static_cast<std::ptrdiff_t>(samples_.size() / 2));
  }
  samples_.push_back(sample);
  if (!have_base_ || t <= base_.stamp_ns) return false;  // already inside the last update
  out = base_;
  return ImuPropagator::propagate_mean(out, samples_, t).has_value();
}

}  // namespace liod
