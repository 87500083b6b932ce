#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "liod/drivers/can/xsens_can.hpp"

namespace liod::drivers::can {
namespace {

CanFrame frame(std::uint32_t id, std::vector<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) f.data[i] = bytes[i];
  return f;
}

XsensCanMessage decode_ok(const CanFrame& f) {
  const XsensCanIds ids;
  const auto kind = ids.kind_of(f);
  EXPECT_TRUE(kind.has_value());
  XsensCanMessage m;
  EXPECT_EQ(decode_xsens_can(kind.value_or(XsensCanKind::kError), f.payload(), m),
            XsensCanStatus::kOk);
  return m;
}

TEST(XsensCan, DefaultIdentifiersFromTheFactSheet) {
  const XsensCanIds ids;
  EXPECT_EQ(ids.id_of(XsensCanKind::kSampleTime), 0x005u);
  EXPECT_EQ(ids.id_of(XsensCanKind::kGroupCounter), 0x006u);
  EXPECT_EQ(ids.id_of(XsensCanKind::kStatusWord), 0x011u);
  EXPECT_EQ(ids.id_of(XsensCanKind::kRateOfTurn), 0x032u);
  EXPECT_EQ(ids.id_of(XsensCanKind::kAcceleration), 0x034u);
  EXPECT_EQ(ids.id_of(XsensCanKind::kRateOfTurnHR), 0x061u);
  EXPECT_EQ(ids.id_of(XsensCanKind::kAccelerationHR), 0x062u);
  EXPECT_EQ(ids.kind_of(frame(0x032, {})), XsensCanKind::kRateOfTurn);
  EXPECT_FALSE(ids.kind_of(frame(0x033 + 0x100, {})));
  CanFrame ext = frame(0x032, {});
  ext.extended = true;
  EXPECT_FALSE(ids.kind_of(ext));  // identifier format differs
  CanFrame err = frame(0x032, {});
  err.error = true;
  EXPECT_FALSE(ids.kind_of(err));
}

TEST(XsensCan, BigEndianScaledVectors) {
  // RateOfTurn 2^-9 rad/s: 0x0200 = 512 -> 1 rad/s, 0xFF00 = -256 -> -0.5, 0x8000 -> -64 (limit).
  XsensCanMessage m = decode_ok(frame(0x032, {0x02, 0x00, 0xFF, 0x00, 0x80, 0x00}));
  EXPECT_DOUBLE_EQ(m.values[0], 1.0);
  EXPECT_DOUBLE_EQ(m.values[1], -0.5);
  EXPECT_DOUBLE_EQ(m.values[2], -64.0);
  EXPECT_TRUE(m.at_range_limit);
  // Acceleration 2^-8 m/s^2: 0x09CF = 2511 -> 9.80859375.
  m = decode_ok(frame(0x034, {0x00, 0x80, 0xFF, 0x80, 0x09, 0xCF}));
  EXPECT_DOUBLE_EQ(m.values[0], 0.5);
  EXPECT_DOUBLE_EQ(m.values[1], -0.5);
  EXPECT_DOUBLE_EQ(m.values[2], 9.80859375);
  EXPECT_FALSE(m.at_range_limit);
  // Quaternion /32767: 0x7FFF -> 1.
  m = decode_ok(frame(0x021, {0x7F, 0xFF, 0x00, 0x00, 0x00, 0x00, 0x80, 0x01}));
  EXPECT_DOUBLE_EQ(m.values[0], 1.0);
  EXPECT_DOUBLE_EQ(m.values[3], -1.0);
  // EulerAngles 2^-7 deg: 0x2D00 = 11520 -> 90 deg.
  m = decode_ok(frame(0x022, {0x2D, 0x00, 0x00, 0x80, 0x00, 0x00}));
  EXPECT_DOUBLE_EQ(m.values[0], 90.0);
  EXPECT_DOUBLE_EQ(m.values[1], 1.0);
  // Temperature 2^-8 deg C, signed: 0xFF00 -> -1.
  m = decode_ok(frame(0x051, {0xFF, 0x00}));
  EXPECT_DOUBLE_EQ(m.values[0], -1.0);
}

TEST(XsensCan, IntegerMessages) {
  EXPECT_EQ(decode_ok(frame(0x005, {0x00, 0x01, 0x86, 0xA0})).integer, 100000u);
  EXPECT_EQ(decode_ok(frame(0x006, {0x12, 0x34})).integer, 0x1234u);
  EXPECT_EQ(decode_ok(frame(0x011, {0x00, 0x00, 0x09, 0x00})).integer, 0x0900u);
  EXPECT_EQ(decode_ok(frame(0x001, {0x01})).integer, 1u);
}

TEST(XsensCan, DeltaVExponent) {
  // 3 x i16 then exponent e: value = raw * 2^-e. raw 0x4000 = 16384 with e = 17 -> 0.125 m/s.
  const XsensCanMessage m = decode_ok(frame(0x031, {0x40, 0x00, 0xC0, 0x00, 0x00, 0x01, 0x11}));
  EXPECT_DOUBLE_EQ(m.values[0], 0.125);
  EXPECT_DOUBLE_EQ(m.values[1], -0.125);
  EXPECT_DOUBLE_EQ(m.values[2], std::ldexp(1.0, -17));
  EXPECT_EQ(m.integer, 17u);
  XsensCanMessage bad;
  const CanFrame f = frame(0x031, {0, 0, 0, 0, 0, 0, 40});
  EXPECT_EQ(decode_xsens_can(XsensCanKind::kDeltaV, f.payload(), bad),
            XsensCanStatus::kBadExponent);
}

TEST(XsensCan, ShortPayloadsAreRejected) {
  for (std::size_t k = 0; k < kXsensCanKindCount; ++k) {
    const auto kind = static_cast<XsensCanKind>(k);
    const std::vector<std::uint8_t> bytes(xsens_can_length(kind) - 1u, 0);
    XsensCanMessage m;
    m.integer = 99;
    EXPECT_EQ(decode_xsens_can(kind, Bytes(bytes.data(), bytes.size()), m),
              XsensCanStatus::kBadLength)
        << to_string(kind);
    EXPECT_EQ(m.integer, 99u);
  }
}

TEST(XsensCan, EncodeDecodeRoundTripEveryKind) {
  std::mt19937 rng(600);
  std::uniform_real_distribution<double> unit(-0.99, 0.99);
  std::uniform_int_distribution<std::uint32_t> u32;
  const XsensCanIds ids;
  // Resolution of each kind per drivers/FORMATS.md §5.7; values are drawn inside +-32767 steps.
  const auto step_of = [](XsensCanKind k) {
    switch (k) {
      case XsensCanKind::kQuaternion:
      case XsensCanKind::kDeltaQ:
        return 1.0 / 32767.0;
      case XsensCanKind::kEulerAngles:
        return 1.0 / 128.0;
      case XsensCanKind::kRateOfTurn:
      case XsensCanKind::kRateOfTurnHR:
        return 1.0 / 512.0;
      case XsensCanKind::kMagneticField:
        return 1.0 / 1024.0;
      case XsensCanKind::kDeltaV:
        return 1e-5;  // only sets the drawn range; the exponent sets the step
      default:
        return 1.0 / 256.0;
    }
  };
  const auto range = [&](XsensCanKind k) { return step_of(k) * 32767.0; };
  for (int i = 0; i < 500; ++i) {
    for (std::size_t k = 0; k < kXsensCanKindCount; ++k) {
      XsensCanMessage in;
      in.kind = static_cast<XsensCanKind>(k);
      const std::uint8_t len = xsens_can_length(in.kind);
      for (double& v : in.values) v = unit(rng) * range(in.kind);
      in.integer = len == 1 ? u32(rng) & 0xFF : len == 2 ? u32(rng) & 0xFFFF : u32(rng);
      CanFrame f;
      ASSERT_EQ(encode_xsens_can(in, ids, f), 0) << to_string(in.kind);
      ASSERT_EQ(ids.kind_of(f), in.kind);
      ASSERT_EQ(f.dlc, len);
      XsensCanMessage out;
      ASSERT_EQ(decode_xsens_can(in.kind, f.payload(), out), XsensCanStatus::kOk);
      const bool is_vector = in.kind >= XsensCanKind::kQuaternion;
      if (!is_vector) {
        EXPECT_EQ(out.integer, in.integer);
        continue;
      }
      const std::size_t n =
          in.kind == XsensCanKind::kTemperature                                        ? 1
          : (in.kind == XsensCanKind::kQuaternion || in.kind == XsensCanKind::kDeltaQ) ? 4
                                                                                       : 3;
      const double step = in.kind == XsensCanKind::kDeltaV
                              ? std::ldexp(1.0, -static_cast<int>(out.integer))
                              : step_of(in.kind);
      for (std::size_t j = 0; j < n; ++j) {
        EXPECT_LE(std::abs(out.values[j] - in.values[j]), 0.5 * step + 1e-12)
            << to_string(in.kind) << " axis " << j;
      }
    }
  }
}

TEST(XsensCan, EncodeClampsToTheI16Range) {
  XsensCanMessage in;
  in.kind = XsensCanKind::kAcceleration;
  in.values = {200.0, -200.0, 1.0, 0.0};
  CanFrame f;
  EXPECT_EQ(encode_xsens_can(in, XsensCanIds{}, f), 2);
  XsensCanMessage out;
  ASSERT_EQ(decode_xsens_can(in.kind, f.payload(), out), XsensCanStatus::kOk);
  EXPECT_DOUBLE_EQ(out.values[0], 32767.0 / 256.0);
  EXPECT_DOUBLE_EQ(out.values[1], -32768.0 / 256.0);
  EXPECT_TRUE(out.at_range_limit);
}

TEST(XsensCan, RandomPayloadsNeverCrash) {
  std::mt19937 rng(31);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> len(0, 8);
  for (int i = 0; i < 40000; ++i) {
    std::array<std::uint8_t, 8> p{};
    for (auto& b : p) b = static_cast<std::uint8_t>(byte(rng));
    const auto kind = static_cast<XsensCanKind>(static_cast<std::size_t>(i) % kXsensCanKindCount);
    const auto n = static_cast<std::size_t>(len(rng));
    XsensCanMessage m;
    const XsensCanStatus s = decode_xsens_can(kind, Bytes(p.data(), n), m);
    ASSERT_EQ(s == XsensCanStatus::kBadLength, n < xsens_can_length(kind));
    if (s == XsensCanStatus::kOk) {
      for (double v : m.values) ASSERT_TRUE(std::isfinite(v));
    }
  }
}

}  // namespace
}  // namespace liod::drivers::can
