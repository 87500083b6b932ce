// The recording faults (sim/recording_faults.hpp) against their definitions: loss fractions and
// burst lengths within statistical bounds on long runs, outages covering their windows, IMU
// dropout windows empty, delay statistics, the extrinsic error of the configured size.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "liod/sim/recording_faults.hpp"

namespace {

using liod::StampNs;
using liod::sim::PacketGrid;
using liod::sim::PacketLoss;
using liod::sim::PacketLossCause;
using liod::sim::PacketLossConfig;
using liod::sim::TimeWindow;

constexpr StampNs kStart = 1'700'000'000'000'000'000LL;

/// An Ouster OS1 at 1024x10: 16 columns of 97.65625 us per packet.
PacketGrid ouster_grid() {
  return PacketGrid{.first_ns = kStart, .group_period_ns = 1e8 / 1024.0, .groups_per_packet = 16};
}

/// Lost fraction and runs of consecutive lost packets.
struct Runs {
  double fraction = 0.0;
  double mean_run = 0.0;
  std::size_t runs = 0;
};

Runs runs_of(const PacketLoss& loss) {
  std::size_t lost = 0;
  std::size_t runs = 0;
  bool in_run = false;
  for (std::uint64_t k = 0; k < loss.packets(); ++k) {
    const bool l = loss.lost(k);
    lost += l ? 1 : 0;
    if (l && !in_run) ++runs;
    in_run = l;
  }
  return {static_cast<double>(lost) / static_cast<double>(loss.packets()),
          runs == 0 ? 0.0 : static_cast<double>(lost) / static_cast<double>(runs), runs};
}

TEST(PacketLoss, IndependentLossesMatchTheProbability) {
  constexpr std::uint64_t kPackets = 400'000;
  for (const double p : {0.01, 0.02, 0.1}) {
    PacketLossConfig c;
    c.probability = p;
    c.seed = 7;
    auto loss = PacketLoss::create(c, ouster_grid(), kPackets);
    ASSERT_TRUE(loss) << loss.error();
    const Runs r = runs_of(*loss);
    // 5 binomial standard deviations.
    const double sigma = std::sqrt(p * (1.0 - p) / kPackets);
    EXPECT_NEAR(r.fraction, p, 5.0 * sigma) << "p " << p;
    // Independent losses: runs are geometric with mean 1 / (1 - p).
    EXPECT_NEAR(r.mean_run, 1.0 / (1.0 - p), 0.05 / (1.0 - p)) << "p " << p;
    EXPECT_EQ(loss->summary().random,
              static_cast<std::uint64_t>(std::llround(r.fraction * kPackets)));
  }
}

TEST(PacketLoss, BurstsHaveTheConfiguredMeanLengthAndFraction) {
  constexpr std::uint64_t kPackets = 2'000'000;
  for (const double mean : {2.0, 5.0, 20.0}) {
    PacketLossConfig c;
    c.probability = 0.02;
    c.mean_burst_packets = mean;
    c.seed = 3;
    auto loss = PacketLoss::create(c, ouster_grid(), kPackets);
    ASSERT_TRUE(loss) << loss.error();
    const Runs r = runs_of(*loss);
    // Runs are geometric (variance mean (mean - 1)); the run count is about p N / mean.
    const double n_runs = static_cast<double>(r.runs);
    const double run_sigma = std::sqrt(mean * (mean - 1.0) / n_runs);
    EXPECT_NEAR(r.mean_run, mean, 5.0 * run_sigma + 1e-9) << "mean " << mean;
    // The lost fraction is a sum of ~n_runs geometric runs: sigma ~ sqrt(n_runs * var) / N.
    const double frac_sigma = std::sqrt(n_runs * mean * mean) / kPackets;
    EXPECT_NEAR(r.fraction, 0.02, 5.0 * frac_sigma) << "mean " << mean;
    EXPECT_EQ(loss->summary().runs, r.runs);
    EXPECT_NEAR(loss->summary().mean_run(), r.mean_run, 1e-12);
  }
}

TEST(PacketLoss, SameSeedSameLossesOtherSeedOthers) {
  PacketLossConfig c;
  c.probability = 0.05;
  c.seed = 11;
  auto a = PacketLoss::create(c, ouster_grid(), 10'000);
  auto b = PacketLoss::create(c, ouster_grid(), 10'000);
  c.seed = 12;
  auto d = PacketLoss::create(c, ouster_grid(), 10'000);
  ASSERT_TRUE(a && b && d);
  std::size_t differ = 0;
  for (std::uint64_t k = 0; k < 10'000; ++k) {
    ASSERT_EQ(a->lost(k), b->lost(k));
    differ += a->lost(k) != d->lost(k) ? 1 : 0;
  }
  EXPECT_GT(differ, 100U);
}

TEST(PacketLoss, OutageLosesExactlyThePacketsThatMeetItsWindow) {
  PacketLossConfig c;
  const TimeWindow w{kStart + 2'000'000'000LL, 500'000'000LL};
  c.outages = {w};
  const PacketGrid g = ouster_grid();
  auto loss = PacketLoss::create(c, g, 100'000);
  ASSERT_TRUE(loss) << loss.error();
  std::size_t lost = 0;
  for (std::uint64_t k = 0; k < loss->packets(); ++k) {
    const bool meets =
        g.packet_begin_ns(k) < w.end_ns() && g.packet_last_firing_end_ns(k) > w.start_ns;
    ASSERT_EQ(loss->lost(k), meets) << "packet " << k;
    if (meets) {
      EXPECT_EQ(loss->cause(k), PacketLossCause::kOutage);
    }
    lost += meets ? 1 : 0;
  }
  // 0.5 s of 1.5625 ms packets, plus at most one straddling each edge.
  EXPECT_GE(lost, 320U);
  EXPECT_LE(lost, 321U);
  EXPECT_EQ(loss->summary().outage, lost);
  EXPECT_EQ(loss->summary().runs, 1U);
}

TEST(PacketLoss, GroupsMapToTheirPacket) {
  PacketLossConfig c;
  c.probability = 0.3;
  auto loss = PacketLoss::create(c, ouster_grid(), 1000);
  ASSERT_TRUE(loss);
  for (std::uint64_t g = 0; g < 16'000; ++g) {
    ASSERT_EQ(loss->group_lost(g), loss->lost(g / 16));
  }
}

TEST(PacketLoss, BadValuesAreRefusedWithTheReason) {
  PacketLossConfig c;
  c.probability = 1.0;
  auto r = PacketLoss::create(c, ouster_grid(), 10);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("0 <= p < 1"), std::string::npos) << r.error();
  c.probability = 0.5;
  c.mean_burst_packets = 0.5;
  r = PacketLoss::create(c, ouster_grid(), 10);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("mean burst"), std::string::npos) << r.error();
  c.probability = 0.9;
  c.mean_burst_packets = 2.0;  // needs >= 9 to lose 90 % in runs
  r = PacketLoss::create(c, ouster_grid(), 10);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("cannot have bursts"), std::string::npos) << r.error();
  c = {};
  c.outages = {TimeWindow{kStart, 0}};
  EXPECT_FALSE(PacketLoss::create(c, ouster_grid(), 10));
}

std::vector<liod::ImuSample> imu_at(double rate_hz, double seconds, StampNs offset_ns) {
  std::vector<liod::ImuSample> out;
  const auto n = static_cast<std::size_t>(rate_hz * seconds);
  for (std::size_t i = 0; i < n; ++i) {
    liod::ImuSample s;
    s.stamp_ns = kStart + offset_ns +
                 static_cast<StampNs>(std::llround(1e9 * static_cast<double>(i) / rate_hz));
    out.push_back(s);
  }
  return out;
}

TEST(ImuDropout, WindowsAreEmptyAndTheRestKept) {
  const StampNs offset = 3'000'000;  // the IMU clock runs 3 ms ahead
  const auto imu = imu_at(200.0, 30.0, offset);
  const std::vector<TimeWindow> w = {{kStart + 5'000'000'000LL, 200'000'000LL},
                                     {kStart + 12'000'000'000LL, 10'000'000'000LL}};
  std::vector<std::size_t> dropped;
  const auto kept = liod::sim::drop_imu_windows(imu, w, offset, &dropped);
  ASSERT_EQ(dropped.size(), 2U);
  EXPECT_EQ(dropped[0], 40U);    // 0.2 s at 200 Hz
  EXPECT_EQ(dropped[1], 2000U);  // 10 s
  EXPECT_EQ(kept.size(), imu.size() - 2040U);
  for (const liod::ImuSample& s : kept) {
    for (const TimeWindow& win : w) {
      ASSERT_FALSE(win.contains(s.stamp_ns - offset));
    }
  }
}

TEST(ImuDelay, MeanAndJitterMatchAndArrivalsStayInOrder) {
  const auto imu = imu_at(200.0, 300.0, 0);
  liod::sim::ImuDelayConfig c;
  c.delay_s = 0.015;
  c.jitter_s = 0.001;
  c.seed = 5;
  const liod::sim::ImuDelays d = liod::sim::imu_host_delays(imu, c);
  ASSERT_EQ(d.delay_ns.size(), imu.size());
  const double n = static_cast<double>(imu.size());
  // A clipped (3 sigma) Gaussian has sigma 0.9866 of the unclipped one; the mean's sigma is
  // jitter / sqrt(n).
  EXPECT_NEAR(d.mean_s, 0.015, 5.0 * c.jitter_s / std::sqrt(n));
  EXPECT_NEAR(d.stddev_s, 0.9866 * c.jitter_s, 0.03 * c.jitter_s);
  EXPECT_GE(d.min_s, 0.015 - 3.0 * c.jitter_s - 1e-9);
  EXPECT_LE(d.max_s, 0.015 + 3.0 * c.jitter_s + 1e-9);
  // 5 ms apart, a 1 ms jitter (clipped at 3 ms) reorders only beyond 5 ms of difference: rare.
  EXPECT_LT(d.raised, imu.size() / 1000);
  for (std::size_t i = 1; i < imu.size(); ++i) {
    ASSERT_LE(imu[i - 1].stamp_ns + d.delay_ns[i - 1], imu[i].stamp_ns + d.delay_ns[i]);
  }
  // A jitter larger than the sample period: raised to keep the order.
  c.jitter_s = 0.004;
  const liod::sim::ImuDelays big = liod::sim::imu_host_delays(imu, c);
  EXPECT_GT(big.raised, 0U);
  for (std::size_t i = 1; i < imu.size(); ++i) {
    ASSERT_LE(imu[i - 1].stamp_ns + big.delay_ns[i - 1], imu[i].stamp_ns + big.delay_ns[i]);
  }
  // No jitter: exactly the constant.
  c.jitter_s = 0.0;
  const liod::sim::ImuDelays flat = liod::sim::imu_host_delays(imu, c);
  for (const StampNs v : flat.delay_ns) {
    ASSERT_EQ(v, 15'000'000);
  }
}

TEST(ExtrinsicError, HasTheConfiguredAngleAndDistance) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.1, -0.2, 0.05);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const double angle = 1.5 * std::numbers::pi / 180.0;
    const auto e = liod::sim::draw_extrinsic_perturbation(angle, 0.03, seed);
    const Eigen::Isometry3d H = e.apply(T);
    const Eigen::AngleAxisd d(H.linear() * T.linear().transpose());
    EXPECT_NEAR(d.angle(), angle, 1e-12) << "seed " << seed;
    EXPECT_NEAR((H.translation() - T.translation()).norm(), 0.03, 1e-12) << "seed " << seed;
    EXPECT_NEAR(e.axis.norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(d.axis().dot(e.axis)), 1.0, 1e-9);
  }
  const auto a = liod::sim::draw_extrinsic_perturbation(0.02, 0.03, 1);
  const auto b = liod::sim::draw_extrinsic_perturbation(0.02, 0.03, 2);
  EXPECT_LT(a.axis.dot(b.axis), 0.999);  // seeded: another seed, another direction
}

}  // namespace
