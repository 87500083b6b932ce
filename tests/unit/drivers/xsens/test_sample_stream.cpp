/// @file test_sample_stream.cpp
/// Device time of the Xsens stream: SampleTimeFine unwrapped across the 32-bit wrap, PacketCounter
/// gaps, duplicates, backward steps and clock jumps counted and never emitted with a wrong stamp,
/// re-anchoring after a device clock reset, rates from DeltaV/DeltaQ.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "liod/drivers/xsens/sample_stream.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr double kRateHz = 400.0;
constexpr std::uint32_t kPeriodTicks = 25;  // 10 kHz / 400 Hz

MtData2 packet(std::uint32_t stf, std::optional<std::uint16_t> counter, double accel_x = 0.0) {
  MtData2 d;
  d.sample_time_fine = stf;
  d.packet_counter = counter;
  d.acceleration_mps2.present = true;
  d.acceleration_mps2.value = Eigen::Vector3d(accel_x, 0.0, 9.81);
  d.rate_of_turn_radps.present = true;
  d.rate_of_turn_radps.value = Eigen::Vector3d(0.01, 0.02, 0.03);
  return d;
}

SampleStreamOptions options_400hz() {
  SampleStreamOptions o;
  o.nominal_rate_hz = kRateHz;
  return o;
}

TEST(XsensSampleStream, UnwrapsAcrossThe32BitWrap) {
  SampleStream stream(options_400hz());
  const std::uint32_t start = 0xFFFFFFFFU - 3 * kPeriodTicks + 7;
  XsensImuSample s;
  std::int64_t first = 0;
  for (int i = 0; i < 10; ++i) {
    const auto stf =
        static_cast<std::uint32_t>(start + static_cast<std::uint32_t>(i) * kPeriodTicks);
    ASSERT_EQ(stream.push(packet(stf, static_cast<std::uint16_t>(65530 + i)), 1000 + i, s),
              SampleVerdict::kAccepted)
        << i;
    if (i == 0) first = s.device_ticks;
    EXPECT_EQ(s.device_ticks, first + i * static_cast<std::int64_t>(kPeriodTicks));
    EXPECT_EQ(s.imu.stamp_ns, s.device_ticks * 100'000);
    EXPECT_EQ(s.host_receive_ns, 1000 + i);
  }
  EXPECT_EQ(first, static_cast<std::int64_t>(start));
  EXPECT_GT(s.device_ticks, static_cast<std::int64_t>(0xFFFFFFFFU));
  EXPECT_EQ(stream.counters().wraps, 1U);
  EXPECT_EQ(stream.counters().lost_packets, 0U);  // the 16-bit counter wrapped too
  EXPECT_EQ(stream.counters().accepted, 10U);
}

TEST(XsensSampleStream, CountsGapsDuplicatesAndBackwardSteps) {
  SampleStream stream(options_400hz());
  XsensImuSample s;
  ASSERT_EQ(stream.push(packet(1000, 1), 0, s), SampleVerdict::kAccepted);
  ASSERT_EQ(stream.push(packet(1025, 2), 0, s), SampleVerdict::kAccepted);
  // Three packets lost.
  ASSERT_EQ(stream.push(packet(1125, 6), 0, s), SampleVerdict::kAccepted);
  EXPECT_EQ(s.device_ticks, 1125);
  EXPECT_EQ(stream.counters().lost_packets, 3U);
  EXPECT_EQ(stream.counters().gap_events, 1U);
  // The same packet again.
  EXPECT_EQ(stream.push(packet(1125, 6), 0, s), SampleVerdict::kDuplicate);
  // Same counter, other time: also a duplicate.
  EXPECT_EQ(stream.push(packet(1150, 6), 0, s), SampleVerdict::kDuplicate);
  // Backwards in time.
  EXPECT_EQ(stream.push(packet(900, 7), 0, s), SampleVerdict::kNonMonotonic);
  // Back on track.
  ASSERT_EQ(stream.push(packet(1150, 7), 0, s), SampleVerdict::kAccepted);
  EXPECT_EQ(s.device_ticks, 1150);
  const auto& c = stream.counters();
  EXPECT_EQ(c.duplicates, 2U);
  EXPECT_EQ(c.non_monotonic, 1U);
  EXPECT_EQ(c.accepted, 4U);
}

TEST(XsensSampleStream, ClockJumpIsDroppedThenReanchoredWhenItPersists) {
  SampleStreamOptions o = options_400hz();
  o.reanchor_after = 3;
  SampleStream stream(o);
  XsensImuSample s;
  std::uint16_t c = 100;
  std::uint32_t t = 50'000;
  for (int i = 0; i < 5; ++i, ++c, t += kPeriodTicks) {
    ASSERT_EQ(stream.push(packet(t, c), 0, s), SampleVerdict::kAccepted);
  }
  // One sample with a time 10 s ahead although the counter advanced by one: dropped.
  EXPECT_EQ(stream.push(packet(t + 100'000, c), 0, s), SampleVerdict::kClockJump);
  ++c;
  t += kPeriodTicks;
  // The next good sample is placed relative to the last good one.
  ASSERT_EQ(stream.push(packet(t, c), 0, s), SampleVerdict::kAccepted);
  EXPECT_EQ(s.device_ticks, static_cast<std::int64_t>(t));
  EXPECT_EQ(s.clock_epoch, 0U);
  // Device reset: the clock restarts near zero and keeps counting.
  std::uint32_t r = 40;
  for (int i = 0; i < 2; ++i) {
    ++c;
    EXPECT_EQ(stream.push(packet(r, c), 0, s), SampleVerdict::kNonMonotonic);
    r += kPeriodTicks;
  }
  ++c;
  ASSERT_EQ(stream.push(packet(r, c), 0, s), SampleVerdict::kAccepted);
  EXPECT_EQ(s.clock_epoch, 1U);
  EXPECT_EQ(s.device_ticks, static_cast<std::int64_t>(r));
  ++c;
  r += kPeriodTicks;
  ASSERT_EQ(stream.push(packet(r, c), 0, s), SampleVerdict::kAccepted);
  EXPECT_EQ(s.device_ticks, static_cast<std::int64_t>(r));
  EXPECT_EQ(stream.counters().reanchors, 1U);
  EXPECT_EQ(stream.counters().clock_jumps, 1U);
  EXPECT_EQ(stream.counters().non_monotonic, 2U);
}

TEST(XsensSampleStream, PacketsThatCannotBeUsedAreCounted) {
  SampleStream stream(options_400hz());
  XsensImuSample s;
  MtData2 no_time = packet(0, 1);
  no_time.sample_time_fine.reset();
  EXPECT_EQ(stream.push(no_time, 0, s), SampleVerdict::kNoTime);
  MtData2 no_gyro = packet(10, 1);
  no_gyro.rate_of_turn_radps.present = false;
  EXPECT_EQ(stream.push(no_gyro, 0, s), SampleVerdict::kNoInertialData);
  EXPECT_EQ(stream.counters().no_time, 1U);
  EXPECT_EQ(stream.counters().no_inertial, 1U);
  EXPECT_EQ(stream.counters().accepted, 0U);
}

TEST(XsensSampleStream, RatesFromIncrements) {
  SampleStream stream(options_400hz());
  const double dt = 1.0 / kRateHz;
  const Eigen::Vector3d omega(1.0, -2.0, 0.5);
  const Eigen::Vector3d accel(0.3, -0.2, 9.7);
  const Eigen::Quaterniond dq(Eigen::AngleAxisd(omega.norm() * dt, omega.normalized()));
  MtData2 d;
  d.sample_time_fine = 77;
  d.delta_v_mps.present = true;
  d.delta_v_mps.value = accel * dt;
  d.delta_q.present = true;
  d.delta_q.value = Eigen::Vector4d(dq.w(), dq.x(), dq.y(), dq.z());
  XsensImuSample s;
  ASSERT_EQ(stream.push(d, 0, s), SampleVerdict::kAccepted);
  EXPECT_TRUE(s.from_increments);
  EXPECT_NEAR((s.imu.gyro_radps - omega).norm(), 0.0, 1e-9);
  EXPECT_NEAR((s.imu.accel_mps2 - accel).norm(), 0.0, 1e-12);
  // Without a nominal rate increments cannot be turned into rates.
  SampleStream unknown_rate;
  EXPECT_EQ(unknown_rate.push(d, 0, s), SampleVerdict::kNoInertialData);
}

TEST(XsensSampleStream, IsolatedCorruptionNeverYieldsAWrongStamp) {
  std::mt19937 rng(2024);
  SampleStream stream(options_400hz());
  std::uint32_t truth = 0xFFFF0000U;  // crosses the 32-bit wrap during the run
  std::uint16_t counter = 65000;
  std::int64_t truth_unwrapped = truth;
  std::int64_t last_stamp = -1;
  int corrupted = 0;
  XsensImuSample s;
  for (int i = 0; i < 20000; ++i) {
    const bool lose = rng() % 50 == 0;
    if (lose) {  // the packet never arrives
      truth += kPeriodTicks;
      truth_unwrapped += kPeriodTicks;
      ++counter;
      continue;
    }
    std::uint32_t sent = truth;
    const bool corrupt = rng() % 20 == 0;
    if (corrupt) {
      ++corrupted;
      switch (rng() % 3) {
        case 0:
          sent = static_cast<std::uint32_t>(rng());
          break;  // garbage time
        case 1:
          sent = truth - kPeriodTicks * static_cast<std::uint32_t>(1 + rng() % 5);
          break;  // backwards
        default:
          sent = truth + 10'000U + static_cast<std::uint32_t>(rng() % 100'000U);
          break;  // jump ahead
      }
    }
    const SampleVerdict v = stream.push(packet(sent, counter), i, s);
    if (v == SampleVerdict::kAccepted) {
      EXPECT_EQ(s.device_ticks, truth_unwrapped) << "sample " << i;
      EXPECT_GT(s.imu.stamp_ns, last_stamp);
      EXPECT_EQ(s.clock_epoch, 0U);
      last_stamp = s.imu.stamp_ns;
    } else {
      EXPECT_TRUE(corrupt) << "good sample " << i << " rejected: " << to_string(v);
    }
    truth += kPeriodTicks;
    truth_unwrapped += kPeriodTicks;
    ++counter;
  }
  const auto& c = stream.counters();
  EXPECT_GT(corrupted, 500);
  EXPECT_EQ(c.reanchors, 0U);
  EXPECT_EQ(c.wraps, 1U);
  EXPECT_GT(c.lost_packets, 0U);
  // Every corruption was either dropped or (a random time that happened to fit) harmless.
  EXPECT_GE(c.non_monotonic + c.clock_jumps + c.duplicates + 1,
            static_cast<std::uint64_t>(corrupted));
}

}  // namespace
}  // namespace liod::drivers::xsens
