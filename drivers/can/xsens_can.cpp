#include "liod/drivers/can/xsens_can.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::can {

namespace {

enum class Layout : std::uint8_t { kU8, kU16, kU32, kI16Vector, kDeltaV };

struct KindInfo {
  const char* name;
  Layout layout;
  std::uint8_t length;  // payload bytes
  std::uint8_t count;   // i16 values (vectors)
  double scale;         // physical value per count
};

constexpr double kQuatScale = 1.0 / 32767.0;
constexpr int kMaxDeltaVExponent = 31;
constexpr std::size_t kDeltaVExponentByte = 6;
constexpr std::int32_t kI16Min = std::numeric_limits<std::int16_t>::min();
constexpr std::int32_t kI16Max = std::numeric_limits<std::int16_t>::max();

// Indexed by XsensCanKind (same order as the enum).
constexpr std::array<KindInfo, kXsensCanKindCount> kKinds = {{
    {"Error", Layout::kU8, 1, 0, 0.0},
    {"Warning", Layout::kU8, 1, 0, 0.0},
    {"SampleTime", Layout::kU32, 4, 0, 0.0},
    {"GroupCounter", Layout::kU16, 2, 0, 0.0},
    {"StatusWord", Layout::kU32, 4, 0, 0.0},
    {"Quaternion", Layout::kI16Vector, 8, 4, kQuatScale},
    {"EulerAngles", Layout::kI16Vector, 6, 3, 0x1p-7},
    {"DeltaV", Layout::kDeltaV, 7, 3, 0.0},
    {"RateOfTurn", Layout::kI16Vector, 6, 3, 0x1p-9},
    {"DeltaQ", Layout::kI16Vector, 8, 4, kQuatScale},
    {"Acceleration", Layout::kI16Vector, 6, 3, 0x1p-8},
    {"FreeAcceleration", Layout::kI16Vector, 6, 3, 0x1p-8},
    {"MagneticField", Layout::kI16Vector, 6, 3, 0x1p-10},
    {"Temperature", Layout::kI16Vector, 2, 1, 0x1p-8},
    {"RateOfTurnHR", Layout::kI16Vector, 6, 3, 0x1p-9},
    {"AccelerationHR", Layout::kI16Vector, 6, 3, 0x1p-8},
}};

const KindInfo& info(XsensCanKind kind) {
  return kKinds[static_cast<std::size_t>(kind)];
}

std::uint32_t load_be(const std::uint8_t* p, int bytes) {
  return static_cast<std::uint32_t>(load_uint_be(p, static_cast<std::size_t>(bytes)));
}

std::int16_t load_be_i16(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(load_be(p, 2)));
}

void store_be(std::uint32_t v, int bytes, std::uint8_t* p) {
  store_uint_be(p, v, static_cast<std::size_t>(bytes));
}

// Rounds value / scale to an i16, clamping; returns true when clamped.
bool store_i16(double value, double scale, std::uint8_t* p) {
  const double steps = std::isnan(value) ? 0.0 : std::round(value / scale);
  const double limited =
      std::clamp(steps, static_cast<double>(kI16Min), static_cast<double>(kI16Max));
  const auto raw = static_cast<std::int16_t>(limited);
  store_be(static_cast<std::uint16_t>(raw), 2, p);
  return limited != steps || std::isnan(value);
}

bool at_limit(std::int16_t raw) {
  return raw == kI16Min || raw == kI16Max;
}

}  // namespace

const char* to_string(XsensCanKind kind) {
  const auto i = static_cast<std::size_t>(kind);
  return i < kKinds.size() ? kKinds[i].name : "unknown";
}

const char* to_string(XsensCanStatus status) {
  switch (status) {
    case XsensCanStatus::kOk:
      return "ok";
    case XsensCanStatus::kBadLength:
      return "bad length";
    case XsensCanStatus::kBadExponent:
      return "bad DeltaV exponent";
  }
  return "unknown";
}

std::optional<XsensCanKind> XsensCanIds::kind_of(const CanFrame& frame) const {
  if (frame.error || frame.remote || frame.extended != extended) return std::nullopt;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == frame.id) return static_cast<XsensCanKind>(i);
  }
  return std::nullopt;
}

std::uint8_t xsens_can_length(XsensCanKind kind) {
  return info(kind).length;
}

XsensCanStatus decode_xsens_can(XsensCanKind kind, Bytes payload, XsensCanMessage& out) {
  const KindInfo& k = info(kind);
  if (payload.size() < k.length) return XsensCanStatus::kBadLength;
  XsensCanMessage m;
  m.kind = kind;
  const std::uint8_t* p = payload.data();
  switch (k.layout) {
    case Layout::kU8:
      m.integer = p[0];
      break;
    case Layout::kU16:
      m.integer = load_be(p, 2);
      break;
    case Layout::kU32:
      m.integer = load_be(p, 4);
      break;
    case Layout::kI16Vector:
      for (std::size_t i = 0; i < k.count; ++i) {
        const std::int16_t raw = load_be_i16(p + 2 * i);
        m.values[i] = raw * k.scale;
        m.at_range_limit = m.at_range_limit || at_limit(raw);
      }
      break;
    case Layout::kDeltaV: {
      const int exponent = p[kDeltaVExponentByte];
      if (exponent > kMaxDeltaVExponent) return XsensCanStatus::kBadExponent;
      m.integer = static_cast<std::uint32_t>(exponent);
      for (std::size_t i = 0; i < k.count; ++i) {
        const std::int16_t raw = load_be_i16(p + 2 * i);
        m.values[i] = std::ldexp(static_cast<double>(raw), -exponent);
        m.at_range_limit = m.at_range_limit || at_limit(raw);
      }
      break;
    }
  }
  out = m;
  return XsensCanStatus::kOk;
}

int encode_xsens_can(const XsensCanMessage& in, const XsensCanIds& ids, CanFrame& out) {
  const KindInfo& k = info(in.kind);
  CanFrame f;
  f.id = ids.id_of(in.kind);
  f.extended = ids.extended;
  f.dlc = k.length;
  std::uint8_t* p = f.data.data();
  int clamped = 0;
  switch (k.layout) {
    case Layout::kU8:
      p[0] = static_cast<std::uint8_t>(in.integer);
      clamped = in.integer > 0xFF ? 1 : 0;
      break;
    case Layout::kU16:
      store_be(in.integer, 2, p);
      clamped = in.integer > 0xFFFF ? 1 : 0;
      break;
    case Layout::kU32:
      store_be(in.integer, 4, p);
      break;
    case Layout::kI16Vector:
      for (std::size_t i = 0; i < k.count; ++i) {
        clamped += store_i16(in.values[i], k.scale, p + 2 * i) ? 1 : 0;
      }
      break;
    case Layout::kDeltaV: {
      double largest = 0.0;
      for (std::size_t i = 0; i < k.count; ++i) {
        if (!std::isnan(in.values[i])) largest = std::max(largest, std::abs(in.values[i]));
      }
      // The largest exponent e with largest * 2^e still inside the i16 range.
      int exponent = kMaxDeltaVExponent;
      while (exponent > 0 && std::ldexp(largest, exponent) > static_cast<double>(kI16Max)) {
        --exponent;
      }
      for (std::size_t i = 0; i < k.count; ++i) {
        clamped += store_i16(in.values[i], std::ldexp(1.0, -exponent), p + 2 * i) ? 1 : 0;
      }
      p[kDeltaVExponentByte] = static_cast<std::uint8_t>(exponent);
      break;
    }
  }
  out = f;
  return clamped;
}

}  // namespace liod::drivers::can
