/// @file mtdata2.cpp
/// MTData2 item decoding and encoding (drivers/FORMATS.md §5.4; value sizes and fixed-point layout
/// from [XS-ROS] xsmessage.c L432-463, L621-640).

#include "liod/drivers/xsens/mtdata2.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/xsens/xbus.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr std::size_t kItemHeaderBytes = 3;  // XDI (2) + size (1)
constexpr std::size_t kMaxItemBytes = 255;
constexpr double kFixed1220Scale = 1048576.0;     // 2^20
constexpr double kFixed1632Scale = 4294967296.0;  // 2^32
constexpr std::size_t kU16Bytes = 2;
constexpr std::size_t kU32Bytes = 4;
constexpr std::size_t kF64Bytes = 8;

template <int N>
bool decode_item(Bytes data, std::uint16_t id, RealItem<N>& item) {
  const auto precision = static_cast<Precision>(id & xdi::kPrecisionMask);
  const std::size_t width = value_bytes(precision);
  if (data.size() != width * N) return false;
  item.present = true;
  item.format.precision = precision;
  item.format.frame = static_cast<CoordinateFrame>(id & xdi::kCoordinateMask);
  for (int i = 0; i < N; ++i) {
    item.value[i] = decode_real(data.data() + width * static_cast<std::size_t>(i), precision);
  }
  return true;
}

/// Decodes one known item; false when its size does not fit. `known` is cleared for unknown ids.
bool decode_known(std::uint16_t id, Bytes data, MtData2& out, bool& known) {
  known = true;
  const std::uint16_t type = id & xdi::kFullTypeMask;
  // The coordinate bits 0b1100 are not a valid frame; treat such an id as unknown.
  if ((id & xdi::kCoordinateMask) == xdi::kCoordinateMask) {
    known = false;
    return true;
  }
  switch (type) {
    case xdi::kPacketCounter:
      if (data.size() != kU16Bytes) return false;
      out.packet_counter = drivers::load_be<std::uint16_t>(data.data());
      return true;
    case xdi::kSampleTimeFine:
      if (data.size() != kU32Bytes) return false;
      out.sample_time_fine = drivers::load_be<std::uint32_t>(data.data());
      return true;
    case xdi::kSampleTimeCoarse:
      if (data.size() != kU32Bytes) return false;
      out.sample_time_coarse = drivers::load_be<std::uint32_t>(data.data());
      return true;
    case xdi::kStatusWord:
      if (data.size() != kU32Bytes) return false;
      out.status_word = drivers::load_be<std::uint32_t>(data.data());
      return true;
    case xdi::kBaroPressure:
      // A real MTi-300 capture (docs of [XS-MTI] test_parse_mdata2_number_formats_2) sends a 4-byte
      // u32 [Pa] even when the identifier asks for float64; the size byte decides.
      if (data.size() == kU32Bytes) {
        out.baro_pressure_pa = drivers::load_be<std::uint32_t>(data.data());
        return true;
      }
      if (data.size() == kF64Bytes && (id & xdi::kPrecisionMask) == 3) {
        const double pa = drivers::load_be<double>(data.data());
        if (!(pa >= 0.0 && pa < 4.0e9)) return false;
        out.baro_pressure_pa = static_cast<std::uint32_t>(std::lround(pa));
        return true;
      }
      return false;
    case xdi::kTemperature:
      return decode_item(data, id, out.temperature_degc);
    case xdi::kQuaternion:
      return decode_item(data, id, out.quaternion);
    case xdi::kRotationMatrix:
      return decode_item(data, id, out.rotation_matrix);
    case xdi::kEulerAngles:
      return decode_item(data, id, out.euler_angles_deg);
    case xdi::kDeltaV:
      return decode_item(data, id, out.delta_v_mps);
    case xdi::kAcceleration:
      return decode_item(data, id, out.acceleration_mps2);
    case xdi::kFreeAcceleration:
      return decode_item(data, id, out.free_acceleration_mps2);
    case xdi::kAccelerationHr:
      return decode_item(data, id, out.acceleration_hr_mps2);
    case xdi::kRateOfTurn:
      return decode_item(data, id, out.rate_of_turn_radps);
    case xdi::kDeltaQ:
      return decode_item(data, id, out.delta_q);
    case xdi::kRateOfTurnHr:
      return decode_item(data, id, out.rate_of_turn_hr_radps);
    case xdi::kMagneticField:
      return decode_item(data, id, out.magnetic_field_au);
    default:
      known = false;
      return true;
  }
}

/// Output cursor of the encoder.
struct Writer {
  std::span<std::uint8_t> out;
  std::size_t n = 0;
  bool ok = true;

  std::uint8_t* item(std::uint16_t id, std::size_t size) {
    if (!ok || size > kMaxItemBytes || out.size() - n < kItemHeaderBytes + size) {
      ok = false;
      return nullptr;
    }
    drivers::store_be(out.data() + n, id);
    out[n + 2] = static_cast<std::uint8_t>(size);
    std::uint8_t* p = out.data() + n + kItemHeaderBytes;
    n += kItemHeaderBytes + size;
    return p;
  }
  template <typename T>
  void scalar(std::uint16_t id, const std::optional<T>& v) {
    if (!v.has_value()) return;
    if (std::uint8_t* p = item(id, sizeof(T))) drivers::store_be(p, *v);
  }
  template <int N>
  void real(std::uint16_t type, const RealItem<N>& v) {
    if (!v.present) return;
    const std::size_t width = value_bytes(v.format.precision);
    std::uint8_t* p = item(make_data_id(type, v.format.precision, v.format.frame), width * N);
    if (p == nullptr) return;
    for (int i = 0; i < N; ++i) {
      encode_real(v.value[i], v.format.precision, p + width * static_cast<std::size_t>(i));
    }
  }
};

}  // namespace

std::string_view to_string(Precision p) {
  switch (p) {
    case Precision::kFloat32:
      return "Float";
    case Precision::kFixed1220:
      return "Fp1220";
    case Precision::kFixed1632:
      return "Fp1632";
    case Precision::kFloat64:
      return "Double";
  }
  return "?";
}

std::string_view to_string(CoordinateFrame f) {
  switch (f) {
    case CoordinateFrame::kEnu:
      return "ENU";
    case CoordinateFrame::kNed:
      return "NED";
    case CoordinateFrame::kNwu:
      return "NWU";
  }
  return "?";
}

std::string_view to_string(MtData2Status s) {
  switch (s) {
    case MtData2Status::kOk:
      return "ok";
    case MtData2Status::kTruncated:
      return "item runs past the payload end";
    case MtData2Status::kBadItemSize:
      return "item size does not match its format";
  }
  return "?";
}

double decode_real(const std::uint8_t* p, Precision precision) {
  switch (precision) {
    case Precision::kFloat32:
      return static_cast<double>(drivers::load_be<float>(p));
    case Precision::kFixed1220:
      return static_cast<double>(drivers::load_be<std::int32_t>(p)) / kFixed1220Scale;
    case Precision::kFixed1632: {
      const auto fraction = drivers::load_be<std::uint32_t>(p);
      const auto integer = drivers::load_be<std::int16_t>(p + kU32Bytes);
      return static_cast<double>(integer) + static_cast<double>(fraction) / kFixed1632Scale;
    }
    case Precision::kFloat64:
      return drivers::load_be<double>(p);
  }
  return 0.0;
}

void encode_real(double value, Precision precision, std::uint8_t* p) {
  if (!std::isfinite(value) && precision != Precision::kFloat32 &&
      precision != Precision::kFloat64) {
    value = 0.0;
  }
  switch (precision) {
    case Precision::kFloat32:
      drivers::store_be(p, static_cast<float>(value));
      return;
    case Precision::kFixed1220: {
      constexpr double kMax = static_cast<double>(std::numeric_limits<std::int32_t>::max());
      constexpr double kMin = static_cast<double>(std::numeric_limits<std::int32_t>::min());
      const double raw = std::clamp(std::round(value * kFixed1220Scale), kMin, kMax);
      drivers::store_be(p, static_cast<std::int32_t>(raw));
      return;
    }
    case Precision::kFixed1632: {
      constexpr double kMax = 140737488355327.0;   // 2^47 - 1
      constexpr double kMin = -140737488355328.0;  // -2^47
      const auto raw =
          static_cast<std::int64_t>(std::clamp(std::round(value * kFixed1632Scale), kMin, kMax));
      const auto integer = static_cast<std::int16_t>(raw >> 32);
      const auto fraction =
          static_cast<std::uint32_t>(static_cast<std::uint64_t>(raw) & 0xFFFFFFFFU);
      drivers::store_be(p, fraction);
      drivers::store_be(p + kU32Bytes, integer);
      return;
    }
    case Precision::kFloat64:
      drivers::store_be(p, value);
      return;
  }
}

MtData2Status decode_mtdata2(Bytes payload, MtData2& out) {
  out.clear();
  MtData2Status status = MtData2Status::kOk;
  std::size_t offset = 0;
  while (offset < payload.size()) {
    if (payload.size() - offset < kItemHeaderBytes) return MtData2Status::kTruncated;
    const auto id = drivers::load_be<std::uint16_t>(payload.data() + offset);
    const std::size_t size = payload[offset + 2];
    offset += kItemHeaderBytes;
    if (payload.size() - offset < size) return MtData2Status::kTruncated;
    ++out.item_count;
    bool known = true;
    if (!decode_known(id, payload.subspan(offset, size), out, known)) {
      ++out.bad_items;
      status = MtData2Status::kBadItemSize;
    } else if (!known) {
      ++out.unknown_items;
    }
    offset += size;
  }
  return status;
}

std::size_t encode_mtdata2(const MtData2& in, std::span<std::uint8_t> out) {
  Writer w{out};
  w.scalar(xdi::kPacketCounter, in.packet_counter);
  w.scalar(xdi::kSampleTimeFine, in.sample_time_fine);
  w.scalar(xdi::kSampleTimeCoarse, in.sample_time_coarse);
  w.real(xdi::kQuaternion, in.quaternion);
  w.real(xdi::kRotationMatrix, in.rotation_matrix);
  w.real(xdi::kEulerAngles, in.euler_angles_deg);
  w.real(xdi::kAcceleration, in.acceleration_mps2);
  w.real(xdi::kAccelerationHr, in.acceleration_hr_mps2);
  w.real(xdi::kDeltaV, in.delta_v_mps);
  w.real(xdi::kFreeAcceleration, in.free_acceleration_mps2);
  w.real(xdi::kRateOfTurn, in.rate_of_turn_radps);
  w.real(xdi::kRateOfTurnHr, in.rate_of_turn_hr_radps);
  w.real(xdi::kDeltaQ, in.delta_q);
  w.real(xdi::kMagneticField, in.magnetic_field_au);
  w.real(xdi::kTemperature, in.temperature_degc);
  w.scalar(xdi::kBaroPressure, in.baro_pressure_pa);
  w.scalar(xdi::kStatusWord, in.status_word);
  return w.ok ? w.n : 0;
}

std::size_t encode_mtdata2_message(const MtData2& in, std::span<std::uint8_t> out) {
  std::array<std::uint8_t, 1024> payload{};
  const std::size_t n = encode_mtdata2(in, payload);
  if (n == 0) return 0;
  return build_message(MessageId::kMtData2, Bytes{payload.data(), n}, out);
}

Eigen::Quaterniond orientation_in_enu(const Eigen::Vector4d& q_wxyz, CoordinateFrame frame) {
  const Eigen::Quaterniond q_L_S(q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]);
  Eigen::Matrix3d R_enu_L = Eigen::Matrix3d::Identity();
  switch (frame) {
    case CoordinateFrame::kEnu:
      break;
    case CoordinateFrame::kNed:
      R_enu_L << 0, 1, 0, 1, 0, 0, 0, 0, -1;
      break;
    case CoordinateFrame::kNwu:
      R_enu_L << 0, -1, 0, 1, 0, 0, 0, 0, 1;
      break;
  }
  return Eigen::Quaterniond(R_enu_L) * q_L_S;
}

}  // namespace liod::drivers::xsens
