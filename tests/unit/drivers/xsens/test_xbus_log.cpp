/// @file test_xbus_log.cpp
/// The simulator's encoder: ImuSample stream -> Xbus byte log -> parser -> sample stream gives the
/// samples back (device time to 100 us, values to the format's precision, saturation kept).

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "liod/drivers/xsens/xbus_log.hpp"

namespace liod::drivers::xsens {
namespace {

std::vector<ImuSample> random_samples(int n, std::uint32_t seed, StampNs start_ns) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<ImuSample> out(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    ImuSample& s = out[static_cast<std::size_t>(i)];
    s.stamp_ns = start_ns + static_cast<StampNs>(i) * 2'500'000;  // 400 Hz
    s.accel_mps2 = Eigen::Vector3d(g(rng), g(rng), 9.81 + g(rng));
    s.gyro_radps = Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.5;
    s.saturated = rng() % 25 == 0;
  }
  return out;
}

std::vector<XsensImuSample> decode_log(const std::vector<std::uint8_t>& log, double rate_hz) {
  XbusParser parser;
  SampleStreamOptions o;
  o.nominal_rate_hz = rate_hz;
  SampleStream stream(o);
  std::vector<XsensImuSample> out;
  MtData2 d;
  parser.parse(log, [&](const Frame& f) {
    if (f.message_id != static_cast<std::uint8_t>(MessageId::kMtData2)) return;
    if (decode_mtdata2(f.payload, d) != MtData2Status::kOk) return;
    XsensImuSample s;
    if (stream.push(d, 0, s) == SampleVerdict::kAccepted) out.push_back(s);
  });
  return out;
}

TEST(XsensXbusLog, DecodeOfEncodeGivesTheSamplesBack) {
  const Precision precisions[] = {Precision::kFloat32, Precision::kFixed1220, Precision::kFixed1632,
                                  Precision::kFloat64};
  const double tolerance[] = {2e-6, 1e-6, 1e-9, 0.0};
  for (int k = 0; k < 4; ++k) {
    // Start near the 32-bit wrap of SampleTimeFine (2^32 ticks = 429496.7296 s).
    const StampNs start = 429'490'000'000'000LL;
    const auto samples = random_samples(4000, 11U + static_cast<std::uint32_t>(k), start);
    XbusLogOptions o;
    o.precision = precisions[k];
    const auto log = encode_xbus_log(samples, o);
    const auto got = decode_log(log, 400.0);
    ASSERT_EQ(got.size(), samples.size()) << to_string(precisions[k]);
    for (std::size_t i = 0; i < got.size(); ++i) {
      // Device time: the unwrapped tick count continues the first sample's (mod 2^32) value.
      EXPECT_EQ(got[i].imu.stamp_ns - got[0].imu.stamp_ns,
                samples[i].stamp_ns - samples[0].stamp_ns);
      EXPECT_NEAR((got[i].imu.accel_mps2 - samples[i].accel_mps2).norm(), 0.0, tolerance[k] * 10);
      EXPECT_NEAR((got[i].imu.gyro_radps - samples[i].gyro_radps).norm(), 0.0, tolerance[k]);
      EXPECT_EQ(got[i].imu.saturated, samples[i].saturated);
      EXPECT_EQ(got[i].packet_counter, static_cast<std::uint16_t>(i));
    }
    EXPECT_EQ(got[0].device_ticks, (start / kNsPerTick) % (1LL << 32));
  }
}

TEST(XsensXbusLog, IncrementsGiveTheSameRates) {
  const auto samples = random_samples(200, 5, 0);
  XbusLogOptions o;
  o.with_increments = true;
  o.precision = Precision::kFloat64;
  auto log = encode_xbus_log(samples, o);
  // Keep only DeltaV/DeltaQ: decode, drop Acceleration/RateOfTurn, re-encode.
  XbusParser parser;
  std::vector<std::uint8_t> increments_only;
  std::vector<std::uint8_t> msg(256);
  MtData2 d;
  parser.parse(log, [&](const Frame& f) {
    ASSERT_EQ(decode_mtdata2(f.payload, d), MtData2Status::kOk);
    d.acceleration_mps2.present = false;
    d.rate_of_turn_radps.present = false;
    const std::size_t n = encode_mtdata2_message(d, msg);
    increments_only.insert(increments_only.end(), msg.begin(),
                           msg.begin() + static_cast<std::ptrdiff_t>(n));
  });
  const auto got = decode_log(increments_only, 400.0);
  ASSERT_EQ(got.size(), samples.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_TRUE(got[i].from_increments);
    EXPECT_NEAR((got[i].imu.accel_mps2 - samples[i].accel_mps2).norm(), 0.0, 1e-9);
    EXPECT_NEAR((got[i].imu.gyro_radps - samples[i].gyro_radps).norm(), 0.0, 1e-9);
  }
}

}  // namespace
}  // namespace liod::drivers::xsens
