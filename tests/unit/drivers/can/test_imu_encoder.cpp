#include <gtest/gtest.h>

#include <random>

#include "liod/drivers/can/imu_encoder.hpp"

namespace liod::drivers::can {
namespace {

constexpr StampNs kT0 = 1'700'000'000'000'000'000;
constexpr double kRateStepRadps = 1.0 / 128.0 * 3.14159265358979323846 / 180.0;

TEST(CanImuEncoder, J1939FramesAreTheFactSheetIdentifiers) {
  ImuSample s;
  s.stamp_ns = kT0;
  std::array<CanFrame, 2> f;
  EXPECT_EQ(encode_j1939_sample(s, 0x80, J1939AxisOrder::kPayloadSlots, f), 0);
  EXPECT_EQ(f[0].id, 0x0CF02A80u);
  EXPECT_EQ(f[1].id, 0x08F02D80u);
  // Zero rate is raw 32000 (0x7D00), zero acceleration raw 32000 as well.
  EXPECT_EQ(f[0].data[0], 0x00);
  EXPECT_EQ(f[0].data[1], 0x7D);
  EXPECT_EQ(f[1].data[4], 0x00);
  EXPECT_EQ(f[1].data[5], 0x7D);
  EXPECT_EQ(f[0].stamp_ns, kT0);
}

TEST(CanImuEncoder, RoundTripThroughTheAssembler) {
  std::mt19937 rng(8);
  std::normal_distribution<double> gyro(0.0, 1.0);
  std::normal_distribution<double> acc(0.0, 5.0);
  for (const J1939AxisOrder order : {J1939AxisOrder::kPayloadSlots, J1939AxisOrder::kVehicle}) {
    CanImuAssemblerConfig jcfg;
    jcfg.j1939_axis_order = order;
    CanImuAssembler j1939(jcfg);
    CanImuAssemblerConfig xcfg;
    xcfg.protocol = CanImuProtocol::kXsens;
    xcfg.xsens_high_rate = order == J1939AxisOrder::kVehicle;
    CanImuAssembler xsens(xcfg);
    for (int i = 0; i < 300; ++i) {
      ImuSample s;
      s.stamp_ns = kT0 + i * 2'500'000LL;
      s.gyro_radps = {gyro(rng), gyro(rng), gyro(rng)};
      s.accel_mps2 = {acc(rng), acc(rng), 9.81 + acc(rng)};
      s.saturated = i % 50 == 7;
      std::array<CanFrame, 2> jf;
      ASSERT_EQ(encode_j1939_sample(s, 0x90, order, jf), 0);
      ASSERT_FALSE(j1939.push(jf[0]));
      const auto js = j1939.push(jf[1]);
      ASSERT_TRUE(js);
      EXPECT_EQ(js->imu.stamp_ns, s.stamp_ns);
      EXPECT_EQ(js->source_address, 0x90);
      EXPECT_LE((js->imu.gyro_radps - s.gyro_radps).cwiseAbs().maxCoeff(),
                0.5 * kRateStepRadps + 1e-12);
      EXPECT_LE((js->imu.accel_mps2 - s.accel_mps2).cwiseAbs().maxCoeff(), 0.005 + 1e-9);

      std::array<CanFrame, 5> xf;
      const auto ticks = static_cast<std::uint32_t>(i * 25);
      const auto counter = static_cast<std::uint16_t>(i);
      ASSERT_EQ(encode_xsens_sample(s, ticks, counter, xcfg.xsens_ids, xcfg.xsens_high_rate, xf),
                0);
      std::optional<CanImuSample> xs;
      for (const CanFrame& f : xf) {
        ASSERT_FALSE(xs);
        xs = xsens.push(f);
      }
      ASSERT_TRUE(xs);
      EXPECT_EQ(xs->device_ticks_10khz, ticks);
      EXPECT_EQ(xs->group_counter, counter);
      EXPECT_EQ(xs->imu.saturated, s.saturated);
      EXPECT_LE((xs->imu.gyro_radps - s.gyro_radps).cwiseAbs().maxCoeff(), 0.5 / 512.0 + 1e-12);
      EXPECT_LE((xs->imu.accel_mps2 - s.accel_mps2).cwiseAbs().maxCoeff(), 0.5 / 256.0 + 1e-12);
    }
    EXPECT_EQ(j1939.counters().samples, 300u);
    EXPECT_EQ(xsens.counters().samples, 300u);
    EXPECT_EQ(xsens.counters().unpaired_rate + xsens.counters().unpaired_accel, 0u);
  }
}

}  // namespace
}  // namespace liod::drivers::can
