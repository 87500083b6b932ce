// The checks a sensor-clock IMU stream passes before the estimator (imu_arrival_guard.hpp): the
// warm-up consensus, the jump-ahead confirmation and the clock model's refusals, on streams whose
// stamps and arrivals are made up here; and the one arrival order of two streams
// (arrival_order.hpp).
#include <gtest/gtest.h>

#include <vector>

#include "liod/core/arrival_order.hpp"
#include "liod/core/imu_arrival_guard.hpp"

namespace liod {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kOffset = 1'700'000'000LL * kNsPerSecond;  // host minus sensor
constexpr StampNs kPeriod = 5 * kMs;                         // 200 Hz

ImuSample at(StampNs stamp_ns) {
  ImuSample s;
  s.stamp_ns = stamp_ns;
  s.accel_mps2 = {0.0, 0.0, 9.81};
  return s;
}

/// Pushes one sample arriving `delay` after its stamp (plus the offset); appends what is released.
void push(ImuArrivalGuard& g, StampNs stamp, StampNs delay, std::vector<ImuRecord>& out) {
  for (const ImuRecord& r : g.push(at(stamp), stamp + kOffset + delay)) out.push_back(r);
}

ImuArrivalGuard make() {
  auto g = ImuArrivalGuard::create();
  EXPECT_TRUE(g) << g.error();
  return std::move(*g);
}

TEST(ImuArrivalGuard, WarmUpHoldsThenReleasesInStampOrder) {
  ImuArrivalGuard g = make();
  std::vector<ImuRecord> out;
  StampNs t = 10 * kNsPerSecond;
  for (std::size_t i = 0; i + 1 < ImuArrivalGuard::kWarmupSamples; ++i, t += kPeriod) {
    push(g, t, kMs, out);
    EXPECT_TRUE(out.empty()) << i;
    ASSERT_TRUE(g.oldest_held_ns());
    EXPECT_EQ(*g.oldest_held_ns(), 10 * kNsPerSecond + kOffset + kMs);
  }
  push(g, t, kMs, out);
  ASSERT_EQ(out.size(), ImuArrivalGuard::kWarmupSamples);
  EXPECT_FALSE(g.oldest_held_ns());
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].sample.stamp_ns, 10 * kNsPerSecond + static_cast<StampNs>(i) * kPeriod);
    EXPECT_EQ(out[i].received_ns, out[i].sample.stamp_ns + kOffset + kMs);
  }
  // Afterwards one in, one out.
  out.clear();
  push(g, t + kPeriod, kMs, out);
  EXPECT_EQ(out.size(), 1U);
  const ImuArrivalCounters& c = g.counters();
  EXPECT_EQ(c.placed + c.unplaced, ImuArrivalGuard::kWarmupSamples + 1);
  EXPECT_EQ(c.rejected, 0U);
}

TEST(ImuArrivalGuard, AStaleDatagramInTheWarmUpIsRejected) {
  ImuArrivalGuard g = make();
  std::vector<ImuRecord> out;
  // The first datagram is stale: its stamp is 40 s older than its arrival says.
  for (const ImuRecord& r :
       g.push(at(10 * kNsPerSecond - 40 * kNsPerSecond), 10 * kNsPerSecond + kOffset)) {
    out.push_back(r);
  }
  StampNs t = 10 * kNsPerSecond + kPeriod;
  for (std::size_t i = 1; i < ImuArrivalGuard::kWarmupSamples; ++i, t += kPeriod) {
    push(g, t, kMs, out);
  }
  EXPECT_EQ(out.size(), ImuArrivalGuard::kWarmupSamples - 1);
  EXPECT_EQ(g.counters().rejected, 1U);
  for (const ImuRecord& r : out) EXPECT_GE(r.sample.stamp_ns, 10 * kNsPerSecond);
}

TEST(ImuArrivalGuard, OneStampFarAheadIsRejectedARealJumpIsConfirmed) {
  ImuArrivalGuard g = make();
  std::vector<ImuRecord> out;
  StampNs t = 10 * kNsPerSecond;
  for (int i = 0; i < 400; ++i, t += kPeriod) push(g, t, kMs, out);  // 2 s: the model is warm
  const std::size_t passed = out.size();
  const std::uint64_t rejected = g.counters().rejected;
  // One corrupted stamp 100 s ahead: rejected, and the stream goes on as before.
  for (const ImuRecord& r : g.push(at(t + 100 * kNsPerSecond), t + kOffset + kMs)) {
    out.push_back(r);
  }
  EXPECT_EQ(out.size(), passed);
  EXPECT_EQ(g.counters().rejected, rejected + 1);
  t += kPeriod;
  push(g, t, kMs, out);
  EXPECT_EQ(out.size(), passed + 1);
  // The sensor clock really jumps 30 s ahead: the first kJumpConfirmSamples - 1 samples are
  // rejected, then the jump is passed on (the clock model starts again and places it later).
  const StampNs jump = 30 * kNsPerSecond;
  const std::size_t before = out.size();
  for (int i = 1; i <= ImuArrivalGuard::kJumpConfirmSamples; ++i) {
    for (const ImuRecord& r : g.push(at(t + jump + i * kPeriod), t + i * kPeriod + kOffset + kMs)) {
      out.push_back(r);
    }
  }
  EXPECT_EQ(out.size(), before + 1);
  EXPECT_EQ(out.back().sample.stamp_ns, t + jump + ImuArrivalGuard::kJumpConfirmSamples * kPeriod);
}

TEST(ImuArrivalGuard, WithoutAReceiveTimeEverySamplePassesUnmapped) {
  ImuArrivalGuard g = make();
  for (int i = 0; i < 3; ++i) {
    const auto out = g.push(at(i * kPeriod), 0);
    ASSERT_EQ(out.size(), 1U);
    EXPECT_FALSE(out[0].mapped);
    EXPECT_EQ(out[0].received_ns, 0);
  }
  EXPECT_EQ(g.counters().unplaced, 3U);
}

TEST(ArrivalOrder, EarlierFirstAndALoneHeadWaitsForTheOtherWatermark) {
  ArrivalHeads h;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kWait);  // nothing queued
  h.imu = 100;
  h.scan = 90;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kScan);
  h.scan = 100;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kImu);  // a tie: the IMU sample first
  // A lone IMU head waits until the LiDAR stream has delivered everything up to it.
  h.scan.reset();
  h.scan_watermark = 99;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kWait);
  h.scan_watermark = 100;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kImu);
  // And a lone scan for the IMU stream.
  h.imu.reset();
  h.scan = 200;
  h.imu_watermark = 150;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kWait);
  h.imu_watermark = 200;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kScan);
  // An unknown receive time (0) goes at once.
  h.scan = 0;
  h.imu_watermark = 0;
  EXPECT_EQ(next_in_arrival_order(h), NextInput::kScan);
}

}  // namespace
}  // namespace liod
