#include "liod/core/imu_arrival_guard.hpp"

#include <algorithm>
#include <cstdlib>
#include <utility>

namespace liod {

std::expected<ImuArrivalGuard, std::string> ImuArrivalGuard::create(
    const ClockMapperConfig& clock) {
  auto mapper = ClockMapper::create(clock);
  if (!mapper) return std::unexpected("clock mapper: " + mapper.error());
  return ImuArrivalGuard(std::move(*mapper));
}

std::optional<StampNs> ImuArrivalGuard::oldest_held_ns() const {
  if (held_count_ == 0) return std::nullopt;
  StampNs oldest = held_[0].received_ns;
  for (std::size_t i = 1; i < held_count_; ++i) oldest = std::min(oldest, held_[i].received_ns);
  return oldest;
}

HostRealNs ImuArrivalGuard::delivered_up_to(HostRealNs delivered) const {
  const std::optional<StampNs> held = oldest_held_ns();
  return held ? std::min(delivered, *held - 1) : delivered;
}

std::span<const ImuRecord> ImuArrivalGuard::push(const ImuSample& sample, StampNs received_ns) {
  out_count_ = 0;
  if (received_ns == 0) {  // no arrival time: nothing to judge, nothing to map
    ++counters_.unplaced;
    out_[out_count_++] = ImuRecord{sample, false, 0, 0};
    return {out_.data(), out_count_};
  }
  if (warm_) {
    pass(sample, received_ns);
    return {out_.data(), out_count_};
  }
  held_[held_count_++] = {sample, received_ns};
  if (held_count_ == kWarmupSamples) release_warmup();
  return {out_.data(), out_count_};
}

/// The offset most held samples agree with (ties: the smallest, i.e. the least delayed); with a
/// majority the agreeing ones go on in stamp order, without one the oldest is rejected.
void ImuArrivalGuard::release_warmup() {
  const auto offset = [](const Held& h) { return h.received_ns - h.sample.stamp_ns; };
  std::size_t best = 0;
  std::size_t best_support = 0;
  for (std::size_t i = 0; i < held_count_; ++i) {
    std::size_t support = 0;
    for (std::size_t j = 0; j < held_count_; ++j) {
      support += std::abs(offset(held_[j]) - offset(held_[i])) <= kWarmupToleranceNs ? 1U : 0U;
    }
    if (support > best_support ||
        (support == best_support && offset(held_[i]) < offset(held_[best]))) {
      best = i;
      best_support = support;
    }
  }
  if (2 * best_support <= held_count_) {  // no majority yet: the oldest goes
    ++counters_.rejected;
    std::move(held_.begin() + 1, held_.begin() + static_cast<std::ptrdiff_t>(held_count_),
              held_.begin());
    --held_count_;
    return;
  }
  const StampNs reference = offset(held_[best]);
  std::size_t agreed = 0;
  for (std::size_t i = 0; i < held_count_; ++i) {
    if (std::abs(offset(held_[i]) - reference) <= kWarmupToleranceNs) {
      held_[agreed++] = held_[i];
    } else {
      ++counters_.rejected;
    }
  }
  std::stable_sort(
      held_.begin(), held_.begin() + static_cast<std::ptrdiff_t>(agreed),
      [](const Held& a, const Held& b) { return a.sample.stamp_ns < b.sample.stamp_ns; });
  warm_ = true;
  held_count_ = 0;
  for (std::size_t i = 0; i < agreed; ++i) pass(held_[i].sample, held_[i].received_ns);
}

/// True while a sample continues an unconfirmed jump of the sensor clock ahead of the host's.
bool ImuArrivalGuard::unconfirmed_jump(StampNs stamp_ns, StampNs received_ns) {
  if (!have_last_) return false;
  if ((stamp_ns - last_stamp_ns_) - (received_ns - last_received_ns_) <= kJumpAheadNs) {
    jump_run_ = 0;
    return false;
  }
  const bool continues =
      jump_run_ > 0 && stamp_ns > jump_stamp_ns_ &&
      std::abs((stamp_ns - jump_stamp_ns_) - (received_ns - jump_received_ns_)) <= kJumpToleranceNs;
  jump_run_ = continues ? jump_run_ + 1 : 1;
  jump_stamp_ns_ = stamp_ns;
  jump_received_ns_ = received_ns;
  if (jump_run_ < kJumpConfirmSamples) return true;
  jump_run_ = 0;
  return false;
}

void ImuArrivalGuard::pass(const ImuSample& sample, StampNs received_ns) {
  if (unconfirmed_jump(sample.stamp_ns, received_ns)) {
    ++counters_.rejected;
    return;
  }
  const ClockMapResult m = clock_.map(static_cast<std::uint64_t>(sample.stamp_ns), received_ns);
  // A repeated or earlier stamp, or one that disagrees with its arrival, would reorder or stall
  // the estimator's IMU stream.
  if (m.status == ClockMapStatus::kDuplicate || m.status == ClockMapStatus::kNonMonotonic ||
      m.status == ClockMapStatus::kSuspect) {
    ++counters_.rejected;
    return;
  }
  have_last_ = true;
  last_stamp_ns_ = sample.stamp_ns;
  last_received_ns_ = received_ns;
  ImuRecord& r = out_[out_count_++];
  r = ImuRecord{sample, false, 0, received_ns};
  if (m.placed()) {
    r.mapped = true;
    r.host_minus_sensor_ns = m.host_ns - sample.stamp_ns;
    ++counters_.placed;
  } else {
    ++counters_.unplaced;
  }
}

}  // namespace liod
