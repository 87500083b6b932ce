/// @file sample_stream.cpp
/// Device-time bookkeeping of the Xsens sample stream (drivers/FORMATS.md §5.5).

#include "liod/drivers/xsens/sample_stream.hpp"

#include <algorithm>
#include <cmath>

namespace liod::drivers::xsens {

std::string_view to_string(SampleVerdict v) {
  switch (v) {
    case SampleVerdict::kAccepted:
      return "accepted";
    case SampleVerdict::kDuplicate:
      return "duplicate";
    case SampleVerdict::kNonMonotonic:
      return "non-monotonic device time";
    case SampleVerdict::kClockJump:
      return "device clock jump";
    case SampleVerdict::kNoTime:
      return "no SampleTimeFine";
    case SampleVerdict::kNoInertialData:
      return "no acceleration / rate of turn";
  }
  return "?";
}

SampleStream::SampleStream(SampleStreamOptions options) : options_(options) {
  if (options_.nominal_rate_hz > 0.0) {
    period_ticks_ = static_cast<double>(kTicksPerSecond) / options_.nominal_rate_hz;
  }
  options_.reanchor_after = std::max(1, options_.reanchor_after);
  if (options_.wrap_ticks < 2 || options_.wrap_ticks > (1ULL << 32U))
    options_.wrap_ticks = 1ULL << 32U;
}

void SampleStream::restart() {
  last_.reset();
  candidate_.reset();
  candidate_run_ = 0;
  last_unwrapped_ = 0;
  ++epoch_;
}

std::int64_t SampleStream::step_ticks(std::uint32_t from, std::uint32_t to) const {
  const auto wrap = static_cast<std::int64_t>(options_.wrap_ticks);
  std::int64_t d = (static_cast<std::int64_t>(to) - static_cast<std::int64_t>(from)) % wrap;
  if (d < 0) d += wrap;
  if (d >= wrap / 2) d -= wrap;  // more than half the modulus forward = a step backwards
  return d;
}

bool SampleStream::consistent(const Anchor& from, std::uint32_t /*raw*/,
                              std::optional<std::uint16_t> counter, std::int64_t dt) const {
  if (dt <= 0) return false;
  if (period_ticks_ > 0.0 && counter.has_value() && from.counter.has_value()) {
    const auto dc = static_cast<std::uint16_t>(*counter - *from.counter);
    if (dc == 0) return false;
    const double expected = static_cast<double>(dc) * period_ticks_;
    const double tolerance = std::max(2.0, options_.period_tolerance * period_ticks_);
    return std::abs(static_cast<double>(dt) - expected) <= tolerance;
  }
  return dt <= options_.max_forward_jump_ticks;
}

bool SampleStream::fill_inertial(const MtData2& packet, XsensImuSample& out) const {
  out.from_increments = false;
  const bool rate_known = options_.nominal_rate_hz > 0.0;
  if (packet.acceleration_mps2.present) {
    out.imu.accel_mps2 = packet.acceleration_mps2.value;
  } else if (packet.acceleration_hr_mps2.present) {
    out.imu.accel_mps2 = packet.acceleration_hr_mps2.value;
  } else if (options_.derive_from_increments && rate_known && packet.delta_v_mps.present) {
    // DeltaV is the velocity increment over one output interval (drivers/FORMATS.md §5.5).
    out.imu.accel_mps2 = packet.delta_v_mps.value * options_.nominal_rate_hz;
    out.from_increments = true;
  } else {
    return false;
  }
  if (packet.rate_of_turn_radps.present) {
    out.imu.gyro_radps = packet.rate_of_turn_radps.value;
  } else if (packet.rate_of_turn_hr_radps.present) {
    out.imu.gyro_radps = packet.rate_of_turn_hr_radps.value;
  } else if (options_.derive_from_increments && rate_known && packet.delta_q.present) {
    // DeltaQ = exp(omega * dt / 2) as a unit quaternion: omega = axis * angle / dt.
    const Eigen::Vector4d& q = packet.delta_q.value;
    const double w = q[0];
    const Eigen::Vector3d v = q.tail<3>();
    const double s = v.norm();
    const double angle_rad = 2.0 * std::atan2(s, w);
    const Eigen::Vector3d rotation =
        s > 1e-15 ? Eigen::Vector3d(v * (angle_rad / s)) : Eigen::Vector3d(2.0 * v);
    out.imu.gyro_radps = rotation * options_.nominal_rate_hz;
    out.from_increments = true;
  } else {
    return false;
  }
  return true;
}

SampleVerdict SampleStream::push(const MtData2& packet, HostRealNs host_receive_ns,
                                 XsensImuSample& out) {
  if (!packet.sample_time_fine.has_value()) {
    ++counters_.no_time;
    return SampleVerdict::kNoTime;
  }
  XsensImuSample sample;
  if (!fill_inertial(packet, sample)) {
    ++counters_.no_inertial;
    return SampleVerdict::kNoInertialData;
  }
  const std::uint32_t raw = *packet.sample_time_fine;
  const std::optional<std::uint16_t> counter = packet.packet_counter;

  std::int64_t unwrapped = raw;
  if (last_.has_value()) {
    const std::int64_t dt = step_ticks(last_->raw_ticks, raw);
    const bool same_counter =
        counter.has_value() && last_->counter.has_value() && *counter == *last_->counter;
    if (dt == 0 || same_counter) {
      ++counters_.duplicates;
      return SampleVerdict::kDuplicate;
    }
    if (!consistent(*last_, raw, counter, dt)) {
      const SampleVerdict verdict =
          dt < 0 ? SampleVerdict::kNonMonotonic : SampleVerdict::kClockJump;
      // Re-anchor once enough consecutive samples agree with each other but not with the past.
      if (candidate_.has_value() &&
          consistent(*candidate_, raw, counter, step_ticks(candidate_->raw_ticks, raw))) {
        ++candidate_run_;
      } else {
        candidate_run_ = 1;
      }
      candidate_ = Anchor{raw, counter};
      if (candidate_run_ < options_.reanchor_after) {
        if (verdict == SampleVerdict::kNonMonotonic) {
          ++counters_.non_monotonic;
        } else {
          ++counters_.clock_jumps;
        }
        return verdict;
      }
      ++epoch_;
      ++counters_.reanchors;
      last_.reset();
      unwrapped = raw;
    } else {
      unwrapped = last_unwrapped_ + dt;
      if (static_cast<std::uint64_t>(raw) < last_->raw_ticks) ++counters_.wraps;
      std::uint64_t lost = 0;
      if (counter.has_value() && last_->counter.has_value()) {
        lost = static_cast<std::uint16_t>(*counter - *last_->counter) - 1U;
      } else if (period_ticks_ > 0.0) {
        const double steps = std::round(static_cast<double>(dt) / period_ticks_);
        if (steps > 1.0) lost = static_cast<std::uint64_t>(steps) - 1U;
      }
      if (lost > 0) {
        counters_.lost_packets += lost;
        ++counters_.gap_events;
      }
    }
  }
  candidate_.reset();
  candidate_run_ = 0;
  last_ = Anchor{raw, counter};
  last_unwrapped_ = unwrapped;

  sample.device_ticks = unwrapped;
  sample.clock_epoch = epoch_;
  sample.host_receive_ns = host_receive_ns;
  sample.imu.stamp_ns = unwrapped * kNsPerTick;
  sample.has_packet_counter = counter.has_value();
  sample.packet_counter = counter.value_or(0);
  sample.status_word = packet.status_word.value_or(0);
  sample.imu.saturated = (sample.status_word & status::kInertialClipMask) != 0;
  if (sample.imu.saturated) ++counters_.saturated;
  ++counters_.accepted;
  out = sample;
  return SampleVerdict::kAccepted;
}

}  // namespace liod::drivers::xsens
