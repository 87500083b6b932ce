// The high-rate poses (imu_rate_poses.hpp) against the brute force: the update's state
// propagated with ImuPropagator::propagate_mean through exactly the samples since the update;
// and the rules that stop them: an IMU gap, a stamp that does not advance, a reset, a stale base.
#include <gtest/gtest.h>

#include <vector>

#include "liod/core/imu_rate_poses.hpp"

namespace liod {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kPeriod = 5 * kMs;

ImuSample sample(StampNs t) {
  ImuSample s;
  s.stamp_ns = t;
  const double x = to_seconds(t);
  s.gyro_radps = {0.1 * std::sin(x), 0.05, 0.2 * std::cos(2 * x)};
  s.accel_mps2 = {0.5 * std::cos(x), 0.2, 9.81};
  return s;
}

NavState base_at(StampNs t) {
  NavState x;
  x.stamp_ns = t;
  x.v_world = {1.0, 0.2, 0.0};
  x.p_world_imu = {3.0, -1.0, 0.5};
  return x;
}

TEST(ImuRatePoses, EachPoseIsTheUpdatePropagatedThroughTheSamplesSinceIt) {
  ImuRatePoses poses;
  NavState out;
  std::vector<ImuSample> all;
  StampNs t = 10 * kNsPerSecond;
  // Samples before the first update give no pose.
  for (int i = 0; i < 20; ++i, t += kPeriod) {
    all.push_back(sample(t));
    EXPECT_FALSE(poses.on_sample(all.back(), out));
  }
  // An update at a stamp between two samples, arriving late (samples after it came already).
  const StampNs update_ns = all[12].stamp_ns + 2 * kMs;
  Mat24 cov = Mat24::Identity() * 0.01;
  poses.on_update(base_at(update_ns), cov);
  EXPECT_EQ(poses.covariance(), cov);
  for (int i = 0; i < 50; ++i, t += kPeriod) {
    all.push_back(sample(t));
    ASSERT_TRUE(poses.on_sample(all.back(), out)) << i;
    // The brute force: from the last sample at or before the update, every one since.
    std::vector<ImuSample> since(all.begin() + 12, all.end());
    NavState expected = base_at(update_ns);
    ASSERT_TRUE(ImuPropagator::propagate_mean(expected, since, t));
    EXPECT_EQ(out.stamp_ns, t);
    EXPECT_TRUE(out.p_world_imu.isApprox(expected.p_world_imu, 1e-12)) << i;
    EXPECT_TRUE(out.R_world_imu.isApprox(expected.R_world_imu, 1e-12)) << i;
    EXPECT_TRUE(out.v_world.isApprox(expected.v_world, 1e-12)) << i;
  }
}

TEST(ImuRatePoses, AGapAStepBackAndAResetStopThePosesUntilTheNextUpdate) {
  ImuRatePoses poses({.imu_gap_ns = 100 * kMs, .max_samples = 4096});
  NavState out;
  StampNs t = 10 * kNsPerSecond;
  poses.on_update(base_at(t), Mat24::Identity());
  t += kPeriod;
  EXPECT_TRUE(poses.on_sample(sample(t), out));
  t += 200 * kMs;  // a gap
  EXPECT_FALSE(poses.on_sample(sample(t), out));
  t += kPeriod;
  EXPECT_FALSE(poses.on_sample(sample(t), out));
  poses.on_update(base_at(t), Mat24::Identity());
  t += kPeriod;
  EXPECT_TRUE(poses.on_sample(sample(t), out));
  EXPECT_FALSE(poses.on_sample(sample(t - kMs), out));  // a stamp going back
  t += kPeriod;
  EXPECT_FALSE(poses.on_sample(sample(t), out));
  poses.on_update(base_at(t), Mat24::Identity());
  poses.on_reset();
  t += kPeriod;
  EXPECT_FALSE(poses.on_sample(sample(t), out));
}

TEST(ImuRatePoses, AStaleBasePausesThePosesCounted) {
  ImuRatePoses poses({.imu_gap_ns = 100 * kMs, .max_samples = 64});
  NavState out;
  StampNs t = 10 * kNsPerSecond;
  poses.on_update(base_at(t), Mat24::Identity());
  int with_pose = 0;
  for (int i = 0; i < 100; ++i) {
    t += kPeriod;
    with_pose += poses.on_sample(sample(t), out) ? 1 : 0;
  }
  EXPECT_EQ(with_pose, 64);          // until the samples filled up
  EXPECT_EQ(poses.overflows(), 2U);  // at the 65th sample, then again 32 samples later
  poses.on_update(base_at(t), Mat24::Identity());
  t += kPeriod;
  EXPECT_TRUE(poses.on_sample(sample(t), out));
}

}  // namespace
}  // namespace liod
