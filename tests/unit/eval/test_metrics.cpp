#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "liod/eval/metrics.hpp"

namespace liod::eval {
namespace {

constexpr StampNs kPeriodNs = 100'000'000;  // 10 Hz

Eigen::Quaterniond random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n01;
  return Eigen::Quaterniond(n01(rng), n01(rng), n01(rng), n01(rng)).normalized();
}

/// A smooth 3D Lissajous-like motion (~3 m/s), heading along the velocity plus roll and pitch.
std::vector<StampedPose> curvy_trajectory(std::size_t n) {
  std::vector<StampedPose> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.1 * static_cast<double>(i);
    StampedPose pose;
    pose.stamp_ns = 1'000'000'000'000 + static_cast<StampNs>(i) * kPeriodNs;
    pose.p = Eigen::Vector3d(60.0 * std::cos(0.05 * t), 40.0 * std::sin(0.08 * t),
                             3.0 * std::sin(0.2 * t));
    const double yaw =
        std::atan2(40.0 * 0.08 * std::cos(0.08 * t), -60.0 * 0.05 * std::sin(0.05 * t));
    pose.q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
             Eigen::AngleAxisd(0.1 * std::sin(0.3 * t), Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(0.05 * std::sin(0.7 * t), Eigen::Vector3d::UnitX());
    out.push_back(pose);
  }
  return out;
}

/// Straight motion along x at spacing_m per 0.1 s (spacing a power of two, so sums are exact).
std::vector<StampedPose> straight_trajectory(std::size_t n, double spacing_m) {
  std::vector<StampedPose> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i].stamp_ns = static_cast<StampNs>(i) * kPeriodNs;
    out[i].p = Eigen::Vector3d(spacing_m * static_cast<double>(i), 0.0, 0.0);
  }
  return out;
}

// ---------------------------------------------------------------- statistics and lengths

TEST(ErrorStats, KnownValues) {
  const std::vector<double> e = {3.0, 1.0, 2.0, 4.0};
  const ErrorStats s = compute_stats(e);
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std_dev, std::sqrt(1.25));
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(compute_stats(std::vector<double>{5.0, 1.0, 2.0}).median, 2.0);
  EXPECT_TRUE(std::isnan(compute_stats({}).rmse));
}

TEST(SegmentLengths, KittiSetForLongPaths) {
  const std::vector<double> kitti = {100, 200, 300, 400, 500, 600, 700, 800};
  EXPECT_EQ(select_segment_lengths(3724.0), kitti);
  EXPECT_EQ(select_segment_lengths(1000.0), kitti);
}

TEST(SegmentLengths, ShorterNiceSetsForShortPaths) {
  // Unit = the largest of {1, 2, 2.5, 5} * 10^k not above path / 16.
  EXPECT_EQ(select_segment_lengths(999.0),
            (std::vector<double>{50, 100, 150, 200, 250, 300, 350, 400}));  // 62.4 -> 50
  EXPECT_EQ(select_segment_lengths(500.0),
            (std::vector<double>{25, 50, 75, 100, 125, 150, 175, 200}));  // 31.25 -> 25
  EXPECT_EQ(select_segment_lengths(58.0),
            (std::vector<double>{2.5, 5, 7.5, 10, 12.5, 15, 17.5, 20}));  // 3.625 -> 2.5
  EXPECT_EQ(select_segment_lengths(160.0),
            (std::vector<double>{10, 20, 30, 40, 50, 60, 70, 80}));  // exactly 10
  const std::vector<double> tiny = select_segment_lengths(0.5);      // 0.03125 -> 0.025
  ASSERT_EQ(tiny.size(), 8u);
  EXPECT_NEAR(tiny.front(), 0.025, 1e-15);
  EXPECT_TRUE(select_segment_lengths(0.0).empty());
  for (double path : {1.0, 7.3, 42.0, 123.0, 640.0, 999.9}) {
    const auto lengths = select_segment_lengths(path);
    ASSERT_EQ(lengths.size(), 8u);
    EXPECT_LE(lengths.back(), 0.5 * path + 1e-12) << path;
    EXPECT_GT(lengths.back(), 0.5 * path * 0.5)
        << path;  // the nice unit is at least half the ideal
  }
}

TEST(RelativeError, ReportsTheLengthSetUsed) {
  const auto short_path = straight_trajectory(401, 0.25);  // 100 m
  const RelativeError r = relative_error(short_path, short_path);
  EXPECT_FALSE(r.kitti_lengths);
  EXPECT_EQ(r.lengths_m, select_segment_lengths(100.0));
  EXPECT_GT(r.num_segments, 0u);
  const auto long_path = straight_trajectory(4801, 0.25);  // 1200 m
  const RelativeError k = relative_error(long_path, long_path);
  EXPECT_TRUE(k.kitti_lengths);
  ASSERT_EQ(k.per_length.size(), 8u);
  // 800 m segments start at frames 0, 10, ..., 1600 (0.25 m spacing: 400 m of starts).
  EXPECT_EQ(k.per_length.back().num_segments, 161u);
  EXPECT_EQ(k.per_length.front().num_segments, 441u);
}

// ---------------------------------------------------------------- Umeyama

TEST(Umeyama, RecoversRandomSimilarityExactly) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix3d R = random_rotation(rng).toRotationMatrix();
    const Eigen::Vector3d t(u(rng), u(rng), u(rng));
    const double s = 0.5 + std::abs(u(rng)) / 10.0;
    std::vector<Eigen::Vector3d> p_est, p_gt, p_gt_rigid;
    for (int i = 0; i < 30; ++i) {
      p_est.emplace_back(u(rng), u(rng), u(rng));
      p_gt.push_back(s * R * p_est.back() + t);
      p_gt_rigid.push_back(R * p_est.back() + t);
    }
    const auto sim = umeyama(p_est, p_gt, true);
    ASSERT_TRUE(sim.has_value()) << sim.error();
    EXPECT_LT((sim->R_gt_est - R).norm(), 1e-10);
    EXPECT_LT((sim->t_gt_est - t).norm(), 1e-9);
    EXPECT_NEAR(sim->scale, s, 1e-12);
    const auto rigid = umeyama(p_est, p_gt_rigid, false);
    ASSERT_TRUE(rigid.has_value()) << rigid.error();
    EXPECT_LT((rigid->R_gt_est - R).norm(), 1e-10);
    EXPECT_LT((rigid->t_gt_est - t).norm(), 1e-9);
    EXPECT_EQ(rigid->scale, 1.0);
  }
}

TEST(Umeyama, MatchesEigenOnNoisyPoints) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  const Eigen::Matrix3d R = random_rotation(rng).toRotationMatrix();
  const Eigen::Vector3d t(1.0, -2.0, 3.0);
  Eigen::Matrix3Xd src(3, 100), dst(3, 100);
  std::vector<Eigen::Vector3d> p_est, p_gt;
  for (int i = 0; i < 100; ++i) {
    src.col(i) = Eigen::Vector3d(u(rng), u(rng), u(rng));
    dst.col(i) = 1.3 * R * src.col(i) + t + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    p_est.push_back(src.col(i));
    p_gt.push_back(dst.col(i));
  }
  for (bool with_scale : {false, true}) {
    const Eigen::Matrix4d oracle = Eigen::umeyama(src, dst, with_scale);
    const auto mine = umeyama(p_est, p_gt, with_scale);
    ASSERT_TRUE(mine.has_value());
    const Eigen::Matrix3d sR = mine->scale * mine->R_gt_est;
    EXPECT_LT((sR - oracle.topLeftCorner<3, 3>()).norm(), 1e-9) << with_scale;
    EXPECT_LT((mine->t_gt_est - oracle.topRightCorner<3, 1>()).norm(), 1e-9) << with_scale;
  }
}

TEST(Umeyama, PlanarPointsGiveAProperRotation) {
  // Coplanar points: Sigma_xy has rank 2, and the SVD alone may return a reflection (eq. 43).
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.2, 1.0).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> p_est, p_gt;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      p_est.emplace_back(i, j * 0.5, 0.0);
      p_gt.push_back(R * p_est.back());
    }
  }
  const auto a = umeyama(p_est, p_gt);
  ASSERT_TRUE(a.has_value());
  EXPECT_NEAR(a->R_gt_est.determinant(), 1.0, 1e-12);
  EXPECT_LT((a->R_gt_est - R).norm(), 1e-10);
}

TEST(Umeyama, RejectsTooFewOrMismatchedPoints) {
  const std::vector<Eigen::Vector3d> two = {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()};
  const std::vector<Eigen::Vector3d> three(3, Eigen::Vector3d::Ones());
  EXPECT_FALSE(umeyama(two, two).has_value());
  EXPECT_FALSE(umeyama(two, three).has_value());
  const auto no_scale = umeyama(three, three, true);  // all points equal: no scale
  ASSERT_FALSE(no_scale.has_value());
  EXPECT_NE(no_scale.error().find("all equal"), std::string::npos);
}

// ---------------------------------------------------------------- association

TEST(Associate, InterpolatesGroundTruthBetweenSamples) {
  // Ground truth at 10 Hz: p = (t, 2t, 0) m, yaw = 0.1 t rad, with a gap from 3.0 s to 5.0 s.
  const auto pose_at = [](double t_s) {
    StampedPose p;
    p.stamp_ns = from_seconds(t_s);
    p.p = Eigen::Vector3d(t_s, 2.0 * t_s, 0.0);
    p.q = Eigen::AngleAxisd(0.1 * t_s, Eigen::Vector3d::UnitZ());
    return p;
  };
  std::vector<StampedPose> gt;
  for (int i = 0; i <= 100; ++i) {
    if (i > 30 && i < 50) continue;
    gt.push_back(pose_at(0.1 * i));
  }
  std::vector<StampedPose> est;
  est.push_back(pose_at(-0.5));  // before the ground truth
  for (int i = 0; i < 100; ++i) est.push_back(pose_at(0.1 * i + 0.037));
  est.push_back(pose_at(10.2));  // after it

  const Association a = associate(gt, est, 0.05);
  EXPECT_EQ(a.num_est, 102u);
  EXPECT_EQ(a.num_outside, 2u);
  // 3.037 s is 37 ms from the 3.0 s sample (kept); 3.137 .. 4.937 s are > 50 ms from any sample.
  EXPECT_EQ(a.num_in_gap, 19u);
  ASSERT_EQ(a.matched(), 100u - 19u);
  for (std::size_t i = 0; i < a.matched(); ++i) {
    EXPECT_EQ(a.gt[i].stamp_ns, a.est[i].stamp_ns);
    EXPECT_LT((a.gt[i].p - a.est[i].p).norm(), 1e-9) << i;
    EXPECT_LT(a.gt[i].q.angularDistance(a.est[i].q), 1e-9) << i;
  }
  // A wider tolerance interpolates across the gap as well.
  EXPECT_EQ(associate(gt, est, 1.0).matched(), 100u);
}

// ---------------------------------------------------------------- full evaluation

TEST(Evaluate, IdentityGivesZeroEverywhere) {
  const auto gt = curvy_trajectory(1500);
  const auto r = evaluate(gt, gt);
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->matched, gt.size());
  EXPECT_LT(r->ate_m.rmse, 1e-9);
  EXPECT_LT(r->ate_m.max, 1e-9);
  EXPECT_LT(r->final_drift_m, 1e-9);
  EXPECT_LT(r->start_aligned_end_drift_m, 1e-9);
  EXPECT_LT(r->rpe.trans_pct, 1e-9);
  EXPECT_LT(r->rpe.rot_deg_per_m, 1e-9);
  EXPECT_GT(r->rpe.num_segments, 100u);
  EXPECT_NEAR(r->duration_s, 149.9, 1e-9);
  EXPECT_GT(r->path_length_m, 300.0);
  EXPECT_FALSE(r->rpe.kitti_lengths);
}

TEST(Evaluate, RigidOffsetIsRemovedByAlignment) {
  const auto gt = curvy_trajectory(1500);
  std::mt19937 rng(5);
  const Eigen::Quaterniond q_off = random_rotation(rng);
  const Eigen::Vector3d t_off(120.0, -35.0, 7.5);
  std::vector<StampedPose> est = gt;
  for (StampedPose& p : est) {
    p.p = q_off * p.p + t_off;
    p.q = q_off * p.q;
  }
  const auto r = evaluate(gt, est);
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_LT(r->ate_m.rmse, 1e-8);
  EXPECT_LT(r->final_drift_m, 1e-8);
  EXPECT_LT(r->start_aligned_end_drift_m, 1e-8);
  EXPECT_LT(r->rpe.trans_pct, 1e-8);
  EXPECT_LT(r->rpe.rot_deg_per_m, 1e-8);
  EXPECT_LT((r->alignment.R_gt_est - q_off.conjugate().toRotationMatrix()).norm(), 1e-10);
  for (std::size_t i = 0; i < gt.size(); i += 100) {
    EXPECT_LT(r->est_aligned[i].q.angularDistance(gt[i].q), 1e-9);
  }

  // A scaled copy is removed only by the Sim(3) alignment.
  for (StampedPose& p : est) p.p *= 0.8;
  EvaluationOptions sim3;
  sim3.align_scale = true;
  const auto scaled = evaluate(gt, est, sim3);
  ASSERT_TRUE(scaled.has_value());
  EXPECT_NEAR(scaled->alignment.scale, 1.25, 1e-10);
  EXPECT_LT(scaled->ate_m.rmse, 1e-8);
  EXPECT_LT(scaled->rpe.trans_pct, 1e-8);
  const auto rigid_only = evaluate(gt, est);
  EXPECT_GT(rigid_only->ate_m.rmse, 1.0);
}

TEST(Evaluate, IsotropicGaussianNoiseGivesSigmaSqrt3) {
  const auto gt = curvy_trajectory(6000);
  std::mt19937 rng(17);
  constexpr double kSigma_m = 0.05;
  std::normal_distribution<double> noise(0.0, kSigma_m);
  std::vector<StampedPose> est = gt;
  for (StampedPose& p : est) p.p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const auto r = evaluate(gt, est);
  ASSERT_TRUE(r.has_value());
  // E[|e|^2] = 3 sigma^2 (less 6 of 3N degrees of freedom taken by the fit); the relative standard
  // deviation of the RMSE over N = 6000 samples is sqrt(6/N)/(2*3) ~ 0.4 %, so 3 % is > 6 sigma.
  EXPECT_NEAR(r->ate_m.rmse, kSigma_m * std::sqrt(3.0), 0.03 * kSigma_m * std::sqrt(3.0));
  // Mean of a chi distribution with 3 degrees of freedom: sigma * 2 sqrt(2 / pi).
  const double expected_mean = kSigma_m * 2.0 * std::sqrt(2.0 / std::numbers::pi);
  EXPECT_NEAR(r->ate_m.mean, expected_mean, 0.03 * expected_mean);
  EXPECT_GT(r->ate_m.max, r->ate_m.rmse);
}

TEST(Evaluate, ScaleDriftGivesKnownRelativeTranslationError) {
  // The estimate stretches the path by (1 + k): every segment's translation is off by k * L.
  constexpr double kDrift = 0.02;
  const auto gt = straight_trajectory(4801, 0.25);  // 1200 m along x
  std::vector<StampedPose> est = gt;
  for (StampedPose& p : est) p.p *= 1.0 + kDrift;
  const auto r = evaluate(gt, est);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->rpe.kitti_lengths);
  EXPECT_NEAR(r->rpe.trans_pct, 100.0 * kDrift, 1e-9);
  for (const SegmentLengthError& e : r->rpe.per_length) {
    EXPECT_NEAR(e.trans_pct, 100.0 * kDrift, 1e-9) << e.length_m;
  }
  EXPECT_LT(r->rpe.rot_deg_per_m, 1e-12);
  // Anchored at the start, the end is off by k * 1200 m; the fit halves it at both ends.
  EXPECT_NEAR(r->start_aligned_end_drift_m, kDrift * 1200.0, 1e-9);
  EXPECT_NEAR(r->final_drift_m, 0.5 * kDrift * 1200.0, 1e-6);
  EXPECT_NEAR(r->path_length_m, 1200.0, 1e-9);
}

TEST(Evaluate, YawRateErrorGivesKnownRelativeRotationError) {
  // The estimate integrates the true motion with an extra yaw rate w in the body frame, so over a
  // segment of length L travelled at speed v its heading is off by w L / v.
  constexpr double kYawRate_radps = 0.002;
  constexpr double kSpeed_mps = 2.5;  // 0.25 m per 0.1 s
  const auto gt = straight_trajectory(4801, 0.25);
  std::vector<StampedPose> est = gt;
  for (std::size_t i = 1; i < est.size(); ++i) {
    const Eigen::Vector3d step_body = gt[i - 1].q.conjugate() * (gt[i].p - gt[i - 1].p);
    est[i].p = est[i - 1].p + est[i - 1].q * step_body;
    est[i].q =
        est[i - 1].q * (gt[i - 1].q.conjugate() * gt[i].q) *
        Eigen::Quaterniond(Eigen::AngleAxisd(kYawRate_radps * 0.1, Eigen::Vector3d::UnitZ()));
  }
  const auto r = evaluate(gt, est);
  ASSERT_TRUE(r.has_value());
  const double expected_deg_per_m = kYawRate_radps / kSpeed_mps * 180.0 / std::numbers::pi;
  EXPECT_NEAR(r->rpe.rot_deg_per_m, expected_deg_per_m, 1e-9);
  for (const SegmentLengthError& e : r->rpe.per_length) {
    EXPECT_NEAR(e.rot_deg_per_m, expected_deg_per_m, 1e-9) << e.length_m;
    // Translation: an arc of length L turning by a = w L / v against the straight segment, whose
    // end differs by L (sin(a)/a - 1, (1 - cos(a))/a) (continuous limit, ~ L a / 2).
    const double a = kYawRate_radps * e.length_m / kSpeed_mps;
    const double expected_pct = 100.0 * std::hypot(std::sin(a) / a - 1.0, (1.0 - std::cos(a)) / a);
    EXPECT_NEAR(e.trans_pct, expected_pct, 0.01 * expected_pct) << e.length_m;
  }
}

TEST(Evaluate, NoOverlapIsAnError) {
  const auto gt = curvy_trajectory(100);
  std::vector<StampedPose> est = gt;
  for (StampedPose& p : est) p.stamp_ns += 1000 * kPeriodNs;
  const auto r = evaluate(gt, est);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("only 0 of 100"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace liod::eval
