#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "liod/drivers/can/imu_assembler.hpp"

namespace liod::drivers::can {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr StampNs kT0 = 1'700'000'000'000'000'000;
constexpr StampNs kMs = 1'000'000;

CanFrame ari_frame(std::array<double, 3> dps, StampNs t, std::uint8_t sa = 0x80) {
  CanFrame f;
  f.extended = true;
  f.id = encode_j1939_id({3, kPgnAngularRate, sa, kJ1939GlobalAddress}).value();
  f.dlc = 8;
  J1939AngularRate m;
  m.rate_dps = dps;
  EXPECT_EQ(encode_angular_rate(m, std::span<std::uint8_t, 8>(f.data)), 0);
  f.stamp_ns = t;
  return f;
}

CanFrame accs_frame(std::array<double, 3> mps2, StampNs t, std::uint8_t sa = 0x80) {
  CanFrame f;
  f.extended = true;
  f.id = encode_j1939_id({2, kPgnAcceleration, sa, kJ1939GlobalAddress}).value();
  f.dlc = 8;
  J1939Acceleration m;
  m.accel_mps2 = mps2;
  EXPECT_EQ(encode_acceleration(m, std::span<std::uint8_t, 8>(f.data)), 0);
  f.stamp_ns = t;
  return f;
}

CanFrame xsens_frame(XsensCanKind kind, std::array<double, 3> v, std::uint32_t integer, StampNs t) {
  XsensCanMessage m;
  m.kind = kind;
  m.values = {v[0], v[1], v[2], 0.0};
  m.integer = integer;
  CanFrame f;
  EXPECT_EQ(encode_xsens_can(m, XsensCanIds{}, f), 0);
  f.stamp_ns = t;
  return f;
}

void expect_partition(const CanImuCounters& c) {
  EXPECT_EQ(c.frames,
            c.ignored + c.malformed + c.invalid_value + c.unstamped + c.non_monotonic + c.accepted);
}

TEST(CanImuAssemblerJ1939, PairsRateAndAcceleration) {
  CanImuAssembler a({});
  EXPECT_FALSE(a.push(ari_frame({1.0, -2.0, 90.0}, kT0)));
  const auto s = a.push(accs_frame({0.5, -0.25, 9.81}, kT0 + 200'000));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->imu.stamp_ns, kT0);  // the first frame of the pair
  EXPECT_NEAR(s->imu.gyro_radps.x(), 1.0 * kDeg, 1e-12);
  EXPECT_NEAR(s->imu.gyro_radps.y(), -2.0 * kDeg, 1e-12);
  EXPECT_NEAR(s->imu.gyro_radps.z(), 90.0 * kDeg, 1e-12);
  EXPECT_NEAR(s->imu.accel_mps2.x(), 0.5, 1e-9);
  EXPECT_NEAR(s->imu.accel_mps2.y(), -0.25, 1e-9);
  EXPECT_NEAR(s->imu.accel_mps2.z(), 9.81, 1e-9);
  EXPECT_FALSE(s->imu.saturated);
  EXPECT_EQ(s->source_address, 0x80);
  EXPECT_FALSE(s->device_ticks_10khz);
  EXPECT_EQ(a.counters().samples, 1u);
  expect_partition(a.counters());
}

TEST(CanImuAssemblerJ1939, VehicleAxisOrderSwapsXAndY) {
  CanImuAssemblerConfig cfg;
  cfg.j1939_axis_order = J1939AxisOrder::kVehicle;
  CanImuAssembler a(cfg);
  a.push(accs_frame({1.0, 2.0, 3.0}, kT0));  // lateral, longitudinal, vertical
  const auto s = a.push(ari_frame({10.0, 20.0, 30.0}, kT0 + 1000));  // pitch, roll, yaw
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->imu.accel_mps2.x(), 2.0, 1e-9);
  EXPECT_NEAR(s->imu.accel_mps2.y(), 1.0, 1e-9);
  EXPECT_NEAR(s->imu.gyro_radps.x(), 20.0 * kDeg, 1e-12);
  EXPECT_NEAR(s->imu.gyro_radps.y(), 10.0 * kDeg, 1e-12);
  EXPECT_NEAR(s->imu.gyro_radps.z(), 30.0 * kDeg, 1e-12);
}

TEST(CanImuAssemblerJ1939, SourceAddressFilterAndOtherPgns) {
  CanImuAssemblerConfig cfg;
  cfg.j1939_source_address = 0x81;
  CanImuAssembler a(cfg);
  EXPECT_FALSE(a.push(ari_frame({0, 0, 0}, kT0, 0x80)));
  EXPECT_FALSE(a.push(accs_frame({0, 0, 0}, kT0 + 1, 0x80)));
  CanFrame other = ari_frame({0, 0, 0}, kT0 + 2, 0x81);
  other.id = encode_j1939_id({6, 65265, 0x81, kJ1939GlobalAddress}).value();  // CCVS
  EXPECT_FALSE(a.push(other));
  CanFrame standard = ari_frame({0, 0, 0}, kT0 + 3, 0x81);
  standard.extended = false;
  standard.id = 0x123;
  EXPECT_FALSE(a.push(standard));
  EXPECT_EQ(a.counters().ignored, 4u);
  EXPECT_FALSE(a.push(ari_frame({0, 0, 0}, kT0 + 4, 0x81)));
  EXPECT_TRUE(a.push(accs_frame({0, 0, 0}, kT0 + 5, 0x81)));
  expect_partition(a.counters());
}

TEST(CanImuAssemblerJ1939, StaleAndRepeatedHalvesAreCountedUnpaired) {
  CanImuAssembler a({});  // 5 ms pairing window
  a.push(ari_frame({1, 1, 1}, kT0));
  a.push(ari_frame({2, 2, 2}, kT0 + 10 * kMs));  // replaces the first rate
  EXPECT_EQ(a.counters().unpaired_rate, 1u);
  EXPECT_FALSE(a.push(accs_frame({0, 0, 9}, kT0 + 20 * kMs)));  // too late for the rate
  EXPECT_EQ(a.counters().unpaired_rate, 2u);
  const auto s = a.push(ari_frame({3, 3, 3}, kT0 + 21 * kMs));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->imu.stamp_ns, kT0 + 20 * kMs);
  EXPECT_NEAR(s->imu.gyro_radps.x(), 3 * kDeg, 1e-12);
  a.push(accs_frame({0, 0, 9}, kT0 + 30 * kMs));
  a.flush();
  EXPECT_EQ(a.counters().unpaired_accel, 1u);
  EXPECT_EQ(a.counters().samples, 1u);
}

TEST(CanImuAssemblerJ1939, InvalidMalformedUnstampedAndBackwardsFramesAreDropped) {
  CanImuAssembler a({});
  CanFrame na = ari_frame({1, 1, 1}, kT0);
  na.data[2] = 0xFF;
  na.data[3] = 0xFF;  // roll rate not available
  EXPECT_FALSE(a.push(na));
  EXPECT_EQ(a.counters().invalid_value, 1u);
  CanFrame shortf = accs_frame({0, 0, 9}, kT0 + 1);
  shortf.dlc = 6;
  EXPECT_FALSE(a.push(shortf));
  EXPECT_EQ(a.counters().malformed, 1u);
  EXPECT_FALSE(a.push(ari_frame({1, 1, 1}, 0)));
  EXPECT_EQ(a.counters().unstamped, 1u);
  EXPECT_FALSE(a.push(ari_frame({1, 1, 1}, kT0 + 100)));
  EXPECT_FALSE(a.push(accs_frame({0, 0, 9}, kT0 + 50)));  // earlier than the previous frame
  EXPECT_EQ(a.counters().non_monotonic, 1u);
  EXPECT_TRUE(a.push(accs_frame({0, 0, 9}, kT0 + 150)));
  expect_partition(a.counters());
}

TEST(CanImuAssemblerJ1939, RangeLimitMarksSaturation) {
  CanImuAssembler a({});
  a.push(ari_frame({-250.0, 0, 0}, kT0));
  const auto s = a.push(accs_frame({0, 0, 9.81}, kT0 + 1));
  ASSERT_TRUE(s);
  EXPECT_TRUE(s->imu.saturated);
}

TEST(CanImuAssemblerXsens, GroupsBySampleTime) {
  CanImuAssemblerConfig cfg;
  cfg.protocol = CanImuProtocol::kXsens;
  CanImuAssembler a(cfg);
  const StampNs t = kT0;
  EXPECT_FALSE(a.push(xsens_frame(XsensCanKind::kSampleTime, {}, 123456, t)));
  EXPECT_FALSE(a.push(xsens_frame(XsensCanKind::kGroupCounter, {}, 7, t + 100'000)));
  EXPECT_FALSE(a.push(xsens_frame(XsensCanKind::kRateOfTurn, {0.5, -1.0, 2.0}, 0, t + 200'000)));
  const auto s =
      a.push(xsens_frame(XsensCanKind::kAcceleration, {0.25, -0.5, 9.8125}, 0, t + 300'000));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->imu.stamp_ns, t);
  EXPECT_EQ(s->device_ticks_10khz, 123456u);
  EXPECT_EQ(s->group_counter, 7);
  EXPECT_DOUBLE_EQ(s->imu.gyro_radps.x(), 0.5);
  EXPECT_DOUBLE_EQ(s->imu.gyro_radps.y(), -1.0);
  EXPECT_DOUBLE_EQ(s->imu.gyro_radps.z(), 2.0);
  EXPECT_DOUBLE_EQ(s->imu.accel_mps2.z(), 9.8125);
  EXPECT_FALSE(s->imu.saturated);
  expect_partition(a.counters());
}

TEST(CanImuAssemblerXsens, IncompleteGroupCountsUnpairedAndClipFlagsSaturate) {
  CanImuAssemblerConfig cfg;
  cfg.protocol = CanImuProtocol::kXsens;
  CanImuAssembler a(cfg);
  StampNs t = kT0;
  a.push(xsens_frame(XsensCanKind::kSampleTime, {}, 100, t));
  a.push(xsens_frame(XsensCanKind::kRateOfTurn, {0.1, 0.1, 0.1}, 0, t + 1000));
  // The next group begins before an acceleration arrived.
  t += 10 * kMs;
  a.push(xsens_frame(XsensCanKind::kSampleTime, {}, 200, t));
  EXPECT_EQ(a.counters().unpaired_rate, 1u);
  a.push(xsens_frame(XsensCanKind::kStatusWord, {}, 1u << 12, t + 1000));  // gyro y clipped
  a.push(xsens_frame(XsensCanKind::kRateOfTurn, {0.2, 0.2, 0.2}, 0, t + 2000));
  const auto s = a.push(xsens_frame(XsensCanKind::kAcceleration, {0, 0, 9}, 0, t + 3000));
  ASSERT_TRUE(s);
  EXPECT_TRUE(s->imu.saturated);
  EXPECT_EQ(s->device_ticks_10khz, 200u);
  EXPECT_FALSE(s->group_counter);
  // Error and warning messages are counted; HR messages are ignored in the normal-rate setting.
  a.push(xsens_frame(XsensCanKind::kError, {}, 1, t + 4000));
  a.push(xsens_frame(XsensCanKind::kWarning, {}, 2, t + 5000));
  a.push(xsens_frame(XsensCanKind::kRateOfTurnHR, {0, 0, 0}, 0, t + 6000));
  EXPECT_EQ(a.counters().device_errors, 1u);
  EXPECT_EQ(a.counters().device_warnings, 1u);
  EXPECT_EQ(a.counters().ignored, 1u);
  expect_partition(a.counters());
}

TEST(CanImuAssemblerXsens, HighRateMessagesWithoutSampleTime) {
  CanImuAssemblerConfig cfg;
  cfg.protocol = CanImuProtocol::kXsens;
  cfg.xsens_high_rate = true;
  CanImuAssembler a(cfg);
  int samples = 0;
  for (int i = 0; i < 10; ++i) {
    const StampNs t = kT0 + i * kMs;
    a.push(xsens_frame(XsensCanKind::kAccelerationHR, {0, 0, 1.0 * i}, 0, t));
    const auto s = a.push(xsens_frame(XsensCanKind::kRateOfTurnHR, {0.01 * i, 0, 0}, 0, t + 10));
    ASSERT_TRUE(s) << i;
    EXPECT_EQ(s->imu.stamp_ns, t);
    EXPECT_DOUBLE_EQ(s->imu.accel_mps2.z(), 1.0 * i);
    EXPECT_NEAR(s->imu.gyro_radps.x(), 0.01 * i, 0.5 / 512.0);
    ++samples;
  }
  EXPECT_EQ(samples, 10);
  EXPECT_EQ(a.counters().unpaired_rate + a.counters().unpaired_accel, 0u);
}

TEST(CanImuAssemblerRobustness, RandomFramesKeepInvariants) {
  std::mt19937 rng(2024);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> len(0, 8);
  std::uniform_int_distribution<int> pick(0, 9);
  std::uniform_int_distribution<StampNs> jitter(-200'000, 2'000'000);
  for (const CanImuProtocol protocol : {CanImuProtocol::kJ1939, CanImuProtocol::kXsens}) {
    CanImuAssemblerConfig cfg;
    cfg.protocol = protocol;
    CanImuAssembler a(cfg);
    StampNs t = kT0;
    StampNs last_sample = 0;
    const std::array<std::uint32_t, 10> ids = {0x0CF02A80, 0x08F02D80, 0x18F02A81, 0x005, 0x006,
                                               0x011,      0x032,      0x034,      0x001, 0x7FF};
    for (int i = 0; i < 30000; ++i) {
      CanFrame f;
      const int k = pick(rng);
      f.id = ids[static_cast<std::size_t>(k)];
      f.extended = f.id > kStandardIdMask;
      f.dlc = static_cast<std::uint8_t>(len(rng));
      for (auto& b : f.data) b = static_cast<std::uint8_t>(byte(rng));
      t += jitter(rng);
      f.stamp_ns = (i % 97 == 0) ? 0 : t;
      const auto s = a.push(f);
      if (s) {
        ASSERT_GE(s->imu.stamp_ns, last_sample);
        ASSERT_GT(s->imu.stamp_ns, 0);
        ASSERT_TRUE(s->imu.gyro_radps.allFinite() && s->imu.accel_mps2.allFinite());
        last_sample = s->imu.stamp_ns;
      }
    }
    a.flush();
    expect_partition(a.counters());
    EXPECT_GT(a.counters().samples, 0u);
    EXPECT_GT(a.counters().non_monotonic, 0u);
  }
}

}  // namespace
}  // namespace liod::drivers::can
