// Clock jumps ahead told from late arrivals (arrival_offset.hpp): a receive gap, a backlog after
// SIGSTOP or a slow bus only delay data and are never a jump; a real jump ahead is found at its
// first datum with its size; the floor follows slow drift of either sign.
#include <gtest/gtest.h>

#include <random>

#include "liod/core/arrival_offset.hpp"

namespace liod {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kOffset = 1'700'000'000LL * kNsPerSecond;  // host minus sensor

TEST(ArrivalOffset, DelaysAndBacklogsAreNoJump) {
  ArrivalOffsetTracker t;
  std::mt19937 rng(1);
  std::uniform_int_distribution<StampNs> jitter(0, 3 * kMs);
  StampNs sensor = 5 * kNsPerSecond;
  for (int i = 0; i < 100; ++i, sensor += 100 * kMs) {
    EXPECT_EQ(t.observe(sensor, sensor + kOffset + jitter(rng)), 0) << i;
  }
  // The process stops for 3 s: the sweep before the stop is completed (stamped on arrival) only
  // by the first datagram after it, then 2.6 s of sweeps are lost and the next ones arrive on
  // time. Sensor step 2.7 s against a host step of 0.1 s: the old step test called it a jump.
  EXPECT_EQ(t.observe(sensor, sensor + kOffset + 2'900 * kMs), 0);
  sensor += 2'700 * kMs;
  EXPECT_EQ(t.observe(sensor, sensor + kOffset + 2 * kMs), 0);
  // A backlog read late: everything 1.5 s late for a while.
  for (int i = 0; i < 20; ++i, sensor += 100 * kMs) {
    EXPECT_EQ(t.observe(sensor, sensor + kOffset + 1'500 * kMs - i * 70 * kMs), 0) << i;
  }
}

TEST(ArrivalOffset, AJumpAheadIsFoundAtOnceWithItsSize) {
  ArrivalOffsetTracker t;
  StampNs sensor = 5 * kNsPerSecond;
  for (int i = 0; i < 50; ++i, sensor += 100 * kMs) {
    ASSERT_EQ(t.observe(sensor, sensor + kOffset + kMs), 0);
  }
  // The sensor clock steps 30 s ahead: arrivals are unchanged, stamps 30 s later.
  const StampNs jump = t.observe(sensor + 30 * kNsPerSecond, sensor + kOffset + kMs);
  EXPECT_NEAR(static_cast<double>(jump), 30.0 * kNsPerSecond, 1.0 * kMs);
  // Below the threshold (1 s by default) it is not a jump.
  ArrivalOffsetTracker u;
  for (int i = 0; i < 50; ++i) ASSERT_EQ(u.observe(i * 100 * kMs, i * 100 * kMs + kOffset), 0);
  EXPECT_EQ(u.observe(5'000 * kMs + 900 * kMs, 5'000 * kMs + kOffset), 0);
  // No arrival time: never a jump.
  EXPECT_EQ(u.observe(1'000 * kNsPerSecond, 0), 0);
}

TEST(ArrivalOffset, FollowsDriftOfEitherSign) {
  for (const double ppm : {-100.0, 100.0}) {
    ArrivalOffsetTracker t;
    // Ten hours at 10 Hz: 3.6 s of relative drift, more than the 1 s jump threshold.
    StampNs worst = 0;
    for (StampNs sensor = 0; sensor < 36'000 * kNsPerSecond; sensor += 100 * kMs) {
      const auto drift = static_cast<StampNs>(static_cast<double>(sensor) * ppm * 1e-6);
      worst = std::max(worst, t.observe(sensor, sensor + kOffset + drift + kMs));
    }
    EXPECT_EQ(worst, 0) << ppm << " ppm";
  }
}

TEST(ArrivalOffset, ResetForgetsTheFloor) {
  ArrivalOffsetTracker t;
  for (int i = 0; i < 10; ++i) ASSERT_EQ(t.observe(i * 100 * kMs, i * 100 * kMs + kOffset), 0);
  t.reset();
  // A new epoch of the sensor clock (30 s ahead) after the reset is the new floor.
  EXPECT_EQ(t.observe(31 * kNsPerSecond, kNsPerSecond + kOffset), 0);
  EXPECT_EQ(t.observe(31 * kNsPerSecond + 100 * kMs, kNsPerSecond + 100 * kMs + kOffset), 0);
  EXPECT_EQ(t.floor_ns(), kOffset - 30 * kNsPerSecond);
}

}  // namespace
}  // namespace liod
