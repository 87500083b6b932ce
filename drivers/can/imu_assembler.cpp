#include "liod/drivers/can/imu_assembler.hpp"

#include <algorithm>
#include <numbers>

namespace liod::drivers::can {

namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;

// J1939 payload slots (pitch/lateral, roll/longitudinal, yaw/vertical) -> IMU x, y, z.
Eigen::Vector3d to_imu_axes(const std::array<double, 3>& slots, J1939AxisOrder order) {
  constexpr std::size_t kPitchOrLateral = 0;
  constexpr std::size_t kRollOrLongitudinal = 1;
  constexpr std::size_t kYawOrVertical = 2;
  if (order == J1939AxisOrder::kVehicle) {
    return {slots[kRollOrLongitudinal], slots[kPitchOrLateral], slots[kYawOrVertical]};
  }
  return {slots[kPitchOrLateral], slots[kRollOrLongitudinal], slots[kYawOrVertical]};
}

}  // namespace

CanImuAssembler::CanImuAssembler(const CanImuAssemblerConfig& config) : config_(config) {}

bool CanImuAssembler::accept_stamp(const CanFrame& frame) {
  if (frame.stamp_ns == 0) {
    ++counters_.unstamped;
    return false;
  }
  if (have_last_ && frame.stamp_ns < last_ns_) {
    ++counters_.non_monotonic;
    return false;
  }
  have_last_ = true;
  last_ns_ = frame.stamp_ns;
  ++counters_.accepted;
  return true;
}

std::optional<CanImuSample> CanImuAssembler::push(const CanFrame& frame) {
  ++counters_.frames;
  return config_.protocol == CanImuProtocol::kJ1939 ? push_j1939(frame) : push_xsens(frame);
}

void CanImuAssembler::drop_pending() {
  if (rate_.valid) ++counters_.unpaired_rate;
  if (accel_.valid) ++counters_.unpaired_accel;
  rate_.valid = false;
  accel_.valid = false;
}

void CanImuAssembler::flush() {
  drop_pending();
  group_ = XsensGroup{};
}

std::optional<CanImuSample> CanImuAssembler::try_pair() {
  if (!rate_.valid || !accel_.valid) return std::nullopt;
  CanImuSample s;
  s.imu.stamp_ns = std::min(rate_.stamp_ns, accel_.stamp_ns);
  s.imu.gyro_radps = rate_.value;
  s.imu.accel_mps2 = accel_.value;
  s.imu.saturated = rate_.at_limit || accel_.at_limit;
  s.source_address = rate_.source_address;
  rate_.valid = false;
  accel_.valid = false;
  ++counters_.samples;
  return s;
}

std::optional<CanImuSample> CanImuAssembler::push_j1939(const CanFrame& frame) {
  if (!frame.extended || frame.error || frame.remote) {
    ++counters_.ignored;
    return std::nullopt;
  }
  const J1939Id id = decode_j1939_id(frame.id);
  const bool is_rate = id.pgn == kPgnAngularRate;
  if ((!is_rate && id.pgn != kPgnAcceleration) ||
      (config_.j1939_source_address && *config_.j1939_source_address != id.source_address)) {
    ++counters_.ignored;
    return std::nullopt;
  }
  Pending incoming;
  J1939Status status = J1939Status::kOk;
  if (is_rate) {
    J1939AngularRate ari;
    status = decode_angular_rate(frame.payload(), ari);
    incoming.value = to_imu_axes(ari.rate_dps, config_.j1939_axis_order) * kRadPerDeg;
    incoming.at_limit = ari.at_range_limit;
  } else {
    J1939Acceleration accs;
    status = decode_acceleration(frame.payload(), accs);
    incoming.value = to_imu_axes(accs.accel_mps2, config_.j1939_axis_order);
    incoming.at_limit = accs.at_range_limit;
  }
  if (status == J1939Status::kBadLength) {
    ++counters_.malformed;
    return std::nullopt;
  }
  if (status != J1939Status::kOk) {
    ++counters_.invalid_value;
    return std::nullopt;
  }
  if (!accept_stamp(frame)) return std::nullopt;
  incoming.valid = true;
  incoming.stamp_ns = frame.stamp_ns;
  incoming.source_address = id.source_address;

  Pending& same = is_rate ? rate_ : accel_;
  Pending& partner = is_rate ? accel_ : rate_;
  if (partner.valid && (partner.source_address != id.source_address ||
                        frame.stamp_ns - partner.stamp_ns > config_.max_pair_gap_ns)) {
    ++(is_rate ? counters_.unpaired_accel : counters_.unpaired_rate);
    partner.valid = false;
  }
  if (same.valid) ++(is_rate ? counters_.unpaired_rate : counters_.unpaired_accel);
  same = incoming;
  return try_pair();
}

void CanImuAssembler::close_group() {
  if (group_.open && !group_.emitted) drop_pending();
  rate_.valid = false;
  accel_.valid = false;
  group_ = XsensGroup{};
}

std::optional<CanImuSample> CanImuAssembler::push_xsens(const CanFrame& frame) {
  const std::optional<XsensCanKind> kind = config_.xsens_ids.kind_of(frame);
  const XsensCanKind rate_kind =
      config_.xsens_high_rate ? XsensCanKind::kRateOfTurnHR : XsensCanKind::kRateOfTurn;
  const XsensCanKind accel_kind =
      config_.xsens_high_rate ? XsensCanKind::kAccelerationHR : XsensCanKind::kAcceleration;
  const bool used =
      kind && (*kind == rate_kind || *kind == accel_kind || *kind == XsensCanKind::kSampleTime ||
               *kind == XsensCanKind::kGroupCounter || *kind == XsensCanKind::kStatusWord ||
               *kind == XsensCanKind::kError || *kind == XsensCanKind::kWarning);
  if (!used) {
    ++counters_.ignored;
    return std::nullopt;
  }
  XsensCanMessage m;
  if (decode_xsens_can(*kind, frame.payload(), m) != XsensCanStatus::kOk) {
    ++counters_.malformed;
    return std::nullopt;
  }
  if (!accept_stamp(frame)) return std::nullopt;

  if (*kind == XsensCanKind::kError) {
    ++counters_.device_errors;
    return std::nullopt;
  }
  if (*kind == XsensCanKind::kWarning) {
    ++counters_.device_warnings;
    return std::nullopt;
  }
  if (group_.open && frame.stamp_ns - group_.first_ns > config_.max_pair_gap_ns) close_group();

  const bool is_rate = *kind == rate_kind;
  const bool is_accel = *kind == accel_kind;
  // A message the open group already holds starts the next group.
  const bool repeats = (*kind == XsensCanKind::kSampleTime && group_.ticks) ||
                       (*kind == XsensCanKind::kGroupCounter && group_.counter) ||
                       (*kind == XsensCanKind::kStatusWord && group_.status) ||
                       ((is_rate || is_accel) && group_.emitted) || (is_rate && rate_.valid) ||
                       (is_accel && accel_.valid);
  if (group_.open && repeats) close_group();
  if (!group_.open) {
    group_.open = true;
    group_.first_ns = frame.stamp_ns;
  }
  switch (*kind) {
    case XsensCanKind::kSampleTime:
      group_.ticks = m.integer;
      return std::nullopt;
    case XsensCanKind::kGroupCounter:
      group_.counter = static_cast<std::uint16_t>(m.integer);
      return std::nullopt;
    case XsensCanKind::kStatusWord:
      group_.status = m.integer;
      return std::nullopt;
    default:
      break;
  }
  Pending& slot = is_rate ? rate_ : accel_;
  slot.valid = true;
  slot.stamp_ns = frame.stamp_ns;
  slot.value = Eigen::Vector3d(m.values[0], m.values[1], m.values[2]);
  slot.at_limit = m.at_range_limit;

  std::optional<CanImuSample> s = try_pair();
  if (!s) return std::nullopt;
  s->imu.stamp_ns = group_.first_ns;
  if (group_.status &&
      (*group_.status & (kXsensStatusClipAccelMask | kXsensStatusClipGyroMask)) != 0) {
    s->imu.saturated = true;
  }
  s->device_ticks_10khz = group_.ticks;
  s->group_counter = group_.counter;
  s->source_address = 0;
  group_.emitted = true;
  return s;
}

}  // namespace liod::drivers::can
