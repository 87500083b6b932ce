#include "liod/drivers/can/imu_encoder.hpp"

#include <numbers>

namespace liod::drivers::can {

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// IMU x, y, z -> J1939 payload slots; the inverse of the assembler's mapping.
std::array<double, 3> to_slots(const Eigen::Vector3d& v, J1939AxisOrder order) {
  if (order == J1939AxisOrder::kVehicle) return {v.y(), v.x(), v.z()};
  return {v.x(), v.y(), v.z()};
}

CanFrame j1939_frame(std::uint8_t priority, std::uint32_t pgn, std::uint8_t source_address,
                     StampNs stamp_ns) {
  CanFrame f;
  f.extended = true;
  f.dlc = kJ1939PayloadBytes;
  // Priority <= 7 and a PDU2 PGN: the identifier always encodes.
  f.id = encode_j1939_id({priority, pgn, source_address, kJ1939GlobalAddress}).value_or(0);
  f.stamp_ns = stamp_ns;
  return f;
}

}  // namespace

int encode_j1939_sample(const ImuSample& sample, std::uint8_t source_address, J1939AxisOrder order,
                        std::array<CanFrame, 2>& out) {
  J1939AngularRate ari;
  ari.rate_dps = to_slots(sample.gyro_radps * kDegPerRad, order);
  J1939Acceleration accs;
  accs.accel_mps2 = to_slots(sample.accel_mps2, order);
  out[0] = j1939_frame(kJ1939RatePriority, kPgnAngularRate, source_address, sample.stamp_ns);
  out[1] = j1939_frame(kJ1939AccelPriority, kPgnAcceleration, source_address, sample.stamp_ns);
  return encode_angular_rate(ari, std::span<std::uint8_t, kJ1939PayloadBytes>(out[0].data)) +
         encode_acceleration(accs, std::span<std::uint8_t, kJ1939PayloadBytes>(out[1].data));
}

int encode_xsens_sample(const ImuSample& sample, std::uint32_t ticks_10khz,
                        std::uint16_t group_counter, const XsensCanIds& ids, bool high_rate,
                        std::array<CanFrame, 5>& out) {
  const auto vector = [](XsensCanKind kind, const Eigen::Vector3d& v) {
    XsensCanMessage m;
    m.kind = kind;
    m.values = {v.x(), v.y(), v.z(), 0.0};
    return m;
  };
  const auto integer = [](XsensCanKind kind, std::uint32_t value) {
    XsensCanMessage m;
    m.kind = kind;
    m.integer = value;
    return m;
  };
  const std::array<XsensCanMessage, 5> messages = {
      integer(XsensCanKind::kSampleTime, ticks_10khz),
      integer(XsensCanKind::kGroupCounter, group_counter),
      integer(XsensCanKind::kStatusWord,
              sample.saturated ? kXsensStatusClipAccelMask | kXsensStatusClipGyroMask : 0u),
      vector(high_rate ? XsensCanKind::kRateOfTurnHR : XsensCanKind::kRateOfTurn,
             sample.gyro_radps),
      vector(high_rate ? XsensCanKind::kAccelerationHR : XsensCanKind::kAcceleration,
             sample.accel_mps2)};
  int clamped = 0;
  for (std::size_t i = 0; i < messages.size(); ++i) {
    clamped += encode_xsens_can(messages[i], ids, out[i]);
    out[i].stamp_ns = sample.stamp_ns;
  }
  return clamped;
}

}  // namespace liod::drivers::can
