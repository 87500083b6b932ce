#pragma once
/// @file xsens_can.hpp
/// Xsens MTi-600 / Avior / Sirius CAN output messages (drivers/FORMATS.md
/// §5.7; Movella "CAN Messages", the Xsens CAN ROS driver's DBC and parser): one message per
/// identifier, big-endian (Motorola) signed integers with power-of-two scaling. The identifiers
/// are configurable on the device; XsensCanIds holds the defaults.
///
/// Fact-sheet conflicts and the choice made here: Quaternion scale 1/32767 (as the parser and
/// DeltaQ; 1/32768 could not represent q0 = 1); Temperature signed (as the DBC); SampleTime in
/// 10 kHz ticks (as the CAN document and parser).
///
/// Thread-safety: pure functions and plain values.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/can/can_frame.hpp"

namespace liod::drivers::can {

/// The Xsens CAN messages liod reads.
enum class XsensCanKind : std::uint8_t {
  kError,             ///< u8 code (0x01 output buffer overflow)
  kWarning,           ///< u8 code
  kSampleTime,        ///< u32, 10 kHz ticks
  kGroupCounter,      ///< u16 frame-group counter
  kStatusWord,        ///< u32 status bits (clip flags in bits 8..13)
  kQuaternion,        ///< 4 x i16 / 32767 (q0, q1, q2, q3)
  kEulerAngles,       ///< 3 x i16 * 2^-7 deg (roll, pitch, yaw)
  kDeltaV,            ///< 3 x i16 * 2^-e m/s, then u8 exponent e
  kRateOfTurn,        ///< 3 x i16 * 2^-9 rad/s
  kDeltaQ,            ///< 4 x i16 / 32767
  kAcceleration,      ///< 3 x i16 * 2^-8 m/s^2
  kFreeAcceleration,  ///< 3 x i16 * 2^-8 m/s^2
  kMagneticField,     ///< 3 x i16 * 2^-10 a.u.
  kTemperature,       ///< i16 * 2^-8 deg C
  kRateOfTurnHR,      ///< 3 x i16 * 2^-9 rad/s
  kAccelerationHR,    ///< 3 x i16 * 2^-8 m/s^2
};
inline constexpr std::size_t kXsensCanKindCount = 16;

/// Name of a kind ("RateOfTurn", ...).
const char* to_string(XsensCanKind kind);

/// StatusWord clip flags: bits 8..10 accelerometer x/y/z, 11..13 gyroscope x/y/z.
inline constexpr std::uint32_t kXsensStatusClipAccelMask = 0x7u << 8;
inline constexpr std::uint32_t kXsensStatusClipGyroMask = 0x7u << 11;

/// The identifier of each message (device defaults; all share one identifier format).
struct XsensCanIds {
  std::array<std::uint32_t, kXsensCanKindCount> ids = {0x001, 0x002, 0x005, 0x006, 0x011, 0x021,
                                                       0x022, 0x031, 0x032, 0x033, 0x034, 0x035,
                                                       0x041, 0x051, 0x061, 0x062};
  bool extended = false;  ///< 29-bit identifiers

  [[nodiscard]] std::uint32_t id_of(XsensCanKind kind) const {
    return ids[static_cast<std::size_t>(kind)];
  }
  /// The kind a frame carries, or nullopt for other identifiers, remote and error frames.
  [[nodiscard]] std::optional<XsensCanKind> kind_of(const CanFrame& frame) const;
};

/// One decoded message. `values` holds the physical values in the order of the kind's comment
/// (unused entries 0); `integer` the code / ticks / counter / status bits of integer messages.
struct XsensCanMessage {
  XsensCanKind kind = XsensCanKind::kError;
  std::array<double, 4> values{};
  std::uint32_t integer = 0;
  /// Some axis at the integer limit (-32768 or 32767): the value may be clipped by the encoding.
  bool at_range_limit = false;
};

enum class XsensCanStatus : std::uint8_t {
  kOk,
  kBadLength,    ///< payload shorter than the message needs
  kBadExponent,  ///< DeltaV exponent above 31
};

const char* to_string(XsensCanStatus status);

/// Payload length a kind needs [bytes].
std::uint8_t xsens_can_length(XsensCanKind kind);

/// Decodes the payload of a frame of `kind` into `out` (written only on kOk).
XsensCanStatus decode_xsens_can(XsensCanKind kind, Bytes payload, XsensCanMessage& out);

/// Encodes `in` as a frame with the identifier from `ids` (stamp 0). Physical values are rounded
/// to the nearest step and clamped to the i16 range; DeltaV picks the largest exponent that fits.
/// Returns the number of clamped values.
int encode_xsens_can(const XsensCanMessage& in, const XsensCanIds& ids, CanFrame& out);

}  // namespace liod::drivers::can
