#pragma once
/// @file j1939.hpp
/// SAE J1939 on CAN 2.0B: the 29-bit identifier (priority, PGN, source address) and the two IMU
/// parameter groups Angular Rate Information (ARI, PGN 61482) and Acceleration Sensor (ACCS, PGN
/// 61485). Facts from drivers/FORMATS.md §6 (Aceinna docs and library, tcan):
/// little-endian u16 per axis, physical = raw * scale + offset; ARI 1/128 deg/s per bit, offset
/// -250 deg/s; ACCS 0.01 m/s^2 per bit, offset -320 m/s^2. J1939-71 parameter ranges for 2-byte
/// values: 0x0000-0xFAFF valid, 0xFB00-0xFDFF reserved, 0xFExx error indicator, 0xFFxx not
/// available.
///
/// Thread-safety: pure functions.

#include <array>
#include <cstdint>
#include <expected>
#include <span>
#include <string>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::can {

inline constexpr std::uint32_t kPgnAngularRate = 61482;    ///< ARI, 0xF02A
inline constexpr std::uint32_t kPgnAcceleration = 61485;   ///< ACCS, 0xF02D
inline constexpr std::uint8_t kJ1939GlobalAddress = 0xFF;  ///< destination "all" / PDU2
inline constexpr std::uint8_t kJ1939PayloadBytes = 8;

/// The fields of a 29-bit J1939 identifier.
struct J1939Id {
  std::uint8_t priority = 6;  ///< 0 (highest) .. 7
  /// Parameter group number (18 bits: extended data page, data page, PF, and PS when PF >= 240).
  std::uint32_t pgn = 0;
  std::uint8_t source_address = 0;
  /// PDU1 (PF < 240): the destination address from PS; PDU2: kJ1939GlobalAddress.
  std::uint8_t destination_address = kJ1939GlobalAddress;

  friend bool operator==(const J1939Id&, const J1939Id&) = default;
};

/// Splits a 29-bit identifier (bits above 28 are ignored).
J1939Id decode_j1939_id(std::uint32_t id29);

/// The 29-bit identifier of `id`; an error names the field out of range (priority > 7, PGN above
/// 18 bits, or a PDU1 PGN with a non-zero low byte).
std::expected<std::uint32_t, std::string> encode_j1939_id(const J1939Id& id);

/// Outcome of decoding one ARI/ACCS payload; anything but kOk means the message is dropped.
enum class J1939Status : std::uint8_t {
  kOk,
  kBadLength,     ///< payload shorter than 8 bytes
  kReserved,      ///< a value in 0xFB00-0xFDFF
  kError,         ///< a value in 0xFE00-0xFEFF: the sensor reports an error
  kNotAvailable,  ///< a value in 0xFF00-0xFFFF: the parameter is not available
};

/// Name of a status ("ok", "bad length", ...).
const char* to_string(J1939Status status);

/// Angular Rate Information, in J1939 order and units.
struct J1939AngularRate {
  std::array<double, 3> rate_dps{};    ///< pitch, roll, yaw rate [deg/s]
  std::array<std::uint16_t, 3> raw{};  ///< the transmitted values
  std::array<std::uint8_t, 3>
      merit{};                   ///< 2-bit figures of merit (pitch, roll, yaw), uninterpreted
  std::uint8_t latency_raw = 0;  ///< byte 7, measurement latency (resolution unverified)
  bool at_range_limit = false;   ///< some axis at raw 0 or 0xFAFF (the encodable range end)
};

/// Acceleration Sensor, in J1939 order and units.
struct J1939Acceleration {
  std::array<double, 3> accel_mps2{};  ///< lateral, longitudinal, vertical [m/s^2]
  std::array<std::uint16_t, 3> raw{};
  std::array<std::uint8_t, 3> merit{};  ///< 2-bit figures of merit, uninterpreted
  std::uint8_t transmit_rate_raw = 0;   ///< 2-bit transmission-rate field of byte 6
  bool at_range_limit = false;
};

inline constexpr double kAriScaleDps = 1.0 / 128.0;
inline constexpr double kAriOffsetDps = -250.0;
inline constexpr double kAccsScaleMps2 = 0.01;
inline constexpr double kAccsOffsetMps2 = -320.0;
inline constexpr std::uint16_t kJ1939MaxValid16 = 0xFAFF;

/// Decodes an ARI payload into `out` (written only on kOk; raw values are written in any case
/// where the length suffices). Any axis outside the valid range makes the whole message invalid.
J1939Status decode_angular_rate(Bytes payload, J1939AngularRate& out);
J1939Status decode_acceleration(Bytes payload, J1939Acceleration& out);

/// Encodes the physical values (rate_dps / accel_mps2, merit, latency / transmit rate; the raw
/// fields are ignored) into 8 bytes. Values outside the range are clamped to it; NaN encodes as
/// "not available". Returns the number of clamped axes.
int encode_angular_rate(const J1939AngularRate& in,
                        std::span<std::uint8_t, kJ1939PayloadBytes> out);
int encode_acceleration(const J1939Acceleration& in,
                        std::span<std::uint8_t, kJ1939PayloadBytes> out);

}  // namespace liod::drivers::can
