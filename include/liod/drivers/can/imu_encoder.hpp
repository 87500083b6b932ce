#pragma once
/// @file imu_encoder.hpp
/// The inverse of CanImuAssembler: the CAN frames a J1939 or Xsens IMU sends for one
/// liod::ImuSample, for the simulator's candump logs and for tests. Values are quantised and
/// clamped by the message encoders (j1939.hpp, xsens_can.hpp).
///
/// Thread-safety: pure functions.

#include <array>
#include <cstdint>

#include "liod/drivers/can/can_frame.hpp"
#include "liod/drivers/can/imu_assembler.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::drivers::can {

inline constexpr std::uint8_t kJ1939RatePriority = 3;   ///< OpenIMU300RI ARI priority
inline constexpr std::uint8_t kJ1939AccelPriority = 2;  ///< OpenIMU300RI ACCS priority

/// ARI then ACCS from `source_address`, both stamped sample.stamp_ns, axes placed so that a
/// CanImuAssembler with the same `order` gives the sample back. Returns the number of clamped axes.
int encode_j1939_sample(const ImuSample& sample, std::uint8_t source_address, J1939AxisOrder order,
                        std::array<CanFrame, 2>& out);

/// SampleTime, GroupCounter, StatusWord (all clip flags when sample.saturated), RateOfTurn and
/// Acceleration (the HR kinds when `high_rate`) with the identifiers of `ids`, all stamped
/// sample.stamp_ns. Returns the number of clamped values.
int encode_xsens_sample(const ImuSample& sample, std::uint32_t ticks_10khz,
                        std::uint16_t group_counter, const XsensCanIds& ids, bool high_rate,
                        std::array<CanFrame, 5>& out);

}  // namespace liod::drivers::can
