#pragma once
/// @file mtdata2.hpp
/// MTData2 (MID 0x36) payloads (drivers/FORMATS.md §5.4): a list of items XDI(u16 BE) | size(u8)
/// | data, decoded by data identifier in every precision (float32, fixed 12.20, fixed 16.32,
/// float64) with the coordinate-frame bits kept; unknown identifiers are skipped by their size.
/// Also the reverse: an encoder of MTData2 payloads (for the simulator and for tests).
/// Pure functions over byte spans; thread-safe; no allocation.
///
/// Frames. Calibrated inertial outputs (Acceleration, RateOfTurn, DeltaV, DeltaQ, MagneticField,
/// the HR variants) are in the sensor frame S printed on the housing, or the object frame O when an
/// alignment rotation is set ([XS-DOC] MT0100P 4.1.1, MT0605P 5.2.1); the coordinate bits of the
/// XDI (ENU / NED / NWU) select the local earth frame L of the orientation outputs (Quaternion,
/// RotationMatrix, EulerAngles) and of FreeAcceleration. liod's IMU frame is S itself, so body
/// vectors are passed through unchanged whatever their coordinate bits; orientations keep their
/// frame tag and can be re-expressed in ENU with orientation_in_enu().

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::xsens {

/// Data identifiers (full type, format bits zero) ([XS-ROS] xsdataidentifier.h).
namespace xdi {
inline constexpr std::uint16_t kTemperature = 0x0810;
inline constexpr std::uint16_t kUtcTime = 0x1010;
inline constexpr std::uint16_t kPacketCounter = 0x1020;
inline constexpr std::uint16_t kSampleTimeFine = 0x1060;
inline constexpr std::uint16_t kSampleTimeCoarse = 0x1070;
inline constexpr std::uint16_t kQuaternion = 0x2010;
inline constexpr std::uint16_t kRotationMatrix = 0x2020;
inline constexpr std::uint16_t kEulerAngles = 0x2030;
inline constexpr std::uint16_t kBaroPressure = 0x3010;
inline constexpr std::uint16_t kDeltaV = 0x4010;
inline constexpr std::uint16_t kAcceleration = 0x4020;
inline constexpr std::uint16_t kFreeAcceleration = 0x4030;
inline constexpr std::uint16_t kAccelerationHr = 0x4040;
inline constexpr std::uint16_t kRateOfTurn = 0x8020;
inline constexpr std::uint16_t kDeltaQ = 0x8030;
inline constexpr std::uint16_t kRateOfTurnHr = 0x8040;
inline constexpr std::uint16_t kMagneticField = 0xC020;
inline constexpr std::uint16_t kStatusWord = 0xE020;

inline constexpr std::uint16_t kFullTypeMask = 0xFFF0;
inline constexpr std::uint16_t kPrecisionMask = 0x0003;
inline constexpr std::uint16_t kCoordinateMask = 0x000C;
}  // namespace xdi

/// Number format of an item (XDI bits 0-1).
enum class Precision : std::uint8_t { kFloat32 = 0, kFixed1220 = 1, kFixed1632 = 2, kFloat64 = 3 };
/// Local earth frame of orientation outputs (XDI bits 2-3).
enum class CoordinateFrame : std::uint8_t { kEnu = 0x0, kNed = 0x4, kNwu = 0x8 };

[[nodiscard]] std::string_view to_string(Precision p);
[[nodiscard]] std::string_view to_string(CoordinateFrame f);

/// Bytes of one value in this precision: 4, 4, 6, 8.
[[nodiscard]] constexpr std::size_t value_bytes(Precision p) {
  switch (p) {
    case Precision::kFloat32:
    case Precision::kFixed1220:
      return 4;
    case Precision::kFixed1632:
      return 6;
    case Precision::kFloat64:
      return 8;
  }
  return 4;
}

/// The data identifier with its format bits.
[[nodiscard]] constexpr std::uint16_t make_data_id(std::uint16_t type, Precision p,
                                                   CoordinateFrame f = CoordinateFrame::kEnu) {
  return static_cast<std::uint16_t>(type | static_cast<std::uint16_t>(p) |
                                    static_cast<std::uint16_t>(f));
}

/// Format of one decoded item.
struct ItemFormat {
  Precision precision = Precision::kFloat32;
  CoordinateFrame frame = CoordinateFrame::kEnu;
};

/// A decoded real-valued item of N values, in wire order.
template <int N>
struct RealItem {
  bool present = false;
  ItemFormat format;
  Eigen::Matrix<double, N, 1> value = Eigen::Matrix<double, N, 1>::Zero();
};
using Vec3Item = RealItem<3>;
using Vec4Item = RealItem<4>;  ///< quaternions: (w, x, y, z) = (q0, q1, q2, q3)
using Mat9Item = RealItem<9>;  ///< rotation matrix elements a..i in wire order
using ScalarItem = RealItem<1>;

/// Status word bits ([XS-CAN] xsens_parser.cpp L314-347; same word as Xbus).
namespace status {
inline constexpr std::uint32_t kSelfTest = 1U << 0U;
inline constexpr std::uint32_t kFilterValid = 1U << 1U;
inline constexpr std::uint32_t kClipAccX = 1U << 8U;
inline constexpr std::uint32_t kClipAccY = 1U << 9U;
inline constexpr std::uint32_t kClipAccZ = 1U << 10U;
inline constexpr std::uint32_t kClipGyrX = 1U << 11U;
inline constexpr std::uint32_t kClipGyrY = 1U << 12U;
inline constexpr std::uint32_t kClipGyrZ = 1U << 13U;
inline constexpr std::uint32_t kClipMagX = 1U << 14U;
inline constexpr std::uint32_t kClipMagY = 1U << 15U;
inline constexpr std::uint32_t kClipMagZ = 1U << 16U;
inline constexpr std::uint32_t kClipping = 1U << 19U;  ///< clipping indication (any sensor)
inline constexpr std::uint32_t kSyncIn = 1U << 21U;
inline constexpr std::uint32_t kSyncOut = 1U << 22U;
/// Accelerometer or gyroscope at its measurement range.
inline constexpr std::uint32_t kInertialClipMask =
    kClipAccX | kClipAccY | kClipAccZ | kClipGyrX | kClipGyrY | kClipGyrZ;
}  // namespace status

/// One decoded MTData2 payload. Units as the device sends them (SI, degrees for Euler angles).
struct MtData2 {
  std::optional<std::uint16_t> packet_counter;
  std::optional<std::uint32_t> sample_time_fine;    ///< [100 us ticks]
  std::optional<std::uint32_t> sample_time_coarse;  ///< [s]
  std::optional<std::uint32_t> status_word;
  std::optional<std::uint32_t> baro_pressure_pa;  ///< [Pa]; always u32 on the wire (see .cpp)
  Vec3Item acceleration_mps2;                     ///< S frame [m/s^2]
  Vec3Item acceleration_hr_mps2;                  ///< S frame [m/s^2], high-rate output
  Vec3Item free_acceleration_mps2;                ///< L frame, gravity removed [m/s^2]
  Vec3Item delta_v_mps;             ///< S frame, velocity increment per output interval [m/s]
  Vec3Item rate_of_turn_radps;      ///< S frame [rad/s]
  Vec3Item rate_of_turn_hr_radps;   ///< S frame [rad/s], high-rate output
  Vec4Item delta_q;                 ///< S frame, orientation increment (w, x, y, z)
  Vec4Item quaternion;              ///< orientation of S in L (w, x, y, z), L = format.frame
  Mat9Item rotation_matrix;         ///< orientation of S in L, wire order
  Vec3Item euler_angles_deg;        ///< roll, pitch, yaw of S in L [deg]
  Vec3Item magnetic_field_au;       ///< S frame [arbitrary units]
  ScalarItem temperature_degc;      ///< [deg C]
  std::uint16_t item_count = 0;     ///< items in the payload (known or not)
  std::uint16_t unknown_items = 0;  ///< items skipped by their size byte
  std::uint16_t bad_items = 0;      ///< known items whose size does not fit their format

  void clear() { *this = MtData2{}; }
};

enum class MtData2Status : std::uint8_t {
  kOk,
  kTruncated,    ///< an item's header or data runs past the payload end; out is incomplete
  kBadItemSize,  ///< a known item's size does not match its precision; that item was skipped
};
[[nodiscard]] std::string_view to_string(MtData2Status s);

/// Decodes an MTData2 payload into `out` (cleared first).
[[nodiscard]] MtData2Status decode_mtdata2(Bytes payload, MtData2& out);

/// One value in a precision (big-endian on the wire; fixed 16.32 is fraction u32 then integer i16).
[[nodiscard]] double decode_real(const std::uint8_t* p, Precision precision);
/// Writes one value; fixed-point values are rounded to the nearest step and saturated to range.
void encode_real(double value, Precision precision, std::uint8_t* p);

/// Writes every present item of `in` (PacketCounter, SampleTimeFine, SampleTimeCoarse, the real
/// items in their own format, BaroPressure, StatusWord) as an MTData2 payload; returns the bytes
/// written, 0 when `out` is too small.
[[nodiscard]] std::size_t encode_mtdata2(const MtData2& in, std::span<std::uint8_t> out);
/// The same, framed as a complete Xbus MTData2 message (standard or extended length).
[[nodiscard]] std::size_t encode_mtdata2_message(const MtData2& in, std::span<std::uint8_t> out);

/// Orientation of S in ENU from a quaternion expressed in `frame` (q_L_S, w x y z):
/// q_ENU_S = q_ENU_L * q_L_S, with R_ENU_NED = [0 1 0; 1 0 0; 0 0 -1] and
/// R_ENU_NWU = [0 -1 0; 1 0 0; 0 0 1].
[[nodiscard]] Eigen::Quaterniond orientation_in_enu(const Eigen::Vector4d& q_wxyz,
                                                    CoordinateFrame frame);

}  // namespace liod::drivers::xsens
