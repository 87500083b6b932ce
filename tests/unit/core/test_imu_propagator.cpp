#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

#include "liod/core/imu_propagator.hpp"
#include "liod/math/numeric_diff.hpp"
#include "liod/sim/imu_model.hpp"
#include "liod/sim/trajectory.hpp"

namespace liod {
namespace {

using math::Mat3;
using math::Vec3;

template <int kN>
Eigen::Matrix<double, kN, 1> random_vec(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  Eigen::Matrix<double, kN, 1> v;
  for (int i = 0; i < kN; ++i) v(i) = n(rng);
  return v;
}

NavState random_state(std::mt19937_64& rng) {
  NavState x;
  x.gravity = math::S2::create(Vec3(0.0, 0.0, -9.81), 9.81).value();
  return boxplus(x, random_vec<ErrIdx::kDim>(rng, 0.5));
}

/// A random state and IMU reading, and the step's F and G over dt_s.
struct RandomStep {
  NavState x;
  Vec3 gyro;
  Vec3 acc;
  Mat24 F;
  Mat24x12 G;
};

RandomStep random_step(std::mt19937_64& rng, double dt_s) {
  RandomStep st;
  st.x = random_state(rng);
  st.gyro = random_vec<3>(rng, 2.0);
  st.acc = random_vec<3>(rng, 5.0) + Vec3(0, 0, 9.81);
  propagate_step_jacobians(st.x, st.gyro, st.acc, dt_s, st.F, st.G);
  return st;
}

/// The discrete model's F and G against central differences of propagate_step itself.
TEST(ImuPropagator, StepJacobiansMatchFiniteDifferences) {
  std::mt19937_64 rng(21);
  for (const double dt : {0.005, 0.05}) {
    for (int trial = 0; trial < 10; ++trial) {
      const RandomStep st = random_step(rng, dt);
      const NavState& x = st.x;
      const Vec3& gyro = st.gyro;
      const Vec3& acc = st.acc;
      const Mat24& F = st.F;
      const Mat24x12& G = st.G;
      const auto plus = [](const NavState& s, const Vec24& d) { return boxplus(s, d); };
      const auto minus = [](const NavState& a, const NavState& b) { return boxminus(a, b); };
      const auto step = [&](const NavState& s) { return propagate_step(s, gyro, acc, dt); };
      const Mat24 F_num = math::numeric_jacobian_manifold<ErrIdx::kDim>(step, x, plus, minus);
      EXPECT_LT((F - F_num).cwiseAbs().maxCoeff(), 1e-7) << "dt " << dt << " trial " << trial;
      const auto noisy = [&](const Vec12& w) { return propagate_step(x, gyro, acc, dt, w); };
      const Mat24x12 G_num = math::numeric_jacobian_manifold<NoiseIdx::kDim>(
          noisy, Vec12::Zero().eval(), math::EuclideanPlus{}, minus);
      EXPECT_LT((G - G_num).cwiseAbs().maxCoeff(), 1e-7) << "dt " << dt << " trial " << trial;
    }
  }
}

/// The structured covariance step against the dense F P F^T + G Q G^T, for F of every shape the
/// model gives (and a P with every entry set).
TEST(ImuPropagator, StructuredCovarianceStepEqualsTheDenseProduct) {
  std::mt19937_64 rng(22);
  for (int trial = 0; trial < 20; ++trial) {
    const RandomStep st = random_step(rng, trial % 2 == 0 ? 0.005 : 0.05);
    const Mat24& F = st.F;
    const Mat24x12& G = st.G;
    Mat24 A;
    for (int i = 0; i < ErrIdx::kDim; ++i) A.col(i) = random_vec<ErrIdx::kDim>(rng, 1.0);
    const Mat24 P0 = A * A.transpose();
    const Vec12 q = random_vec<NoiseIdx::kDim>(rng, 1.0).cwiseAbs();
    const Mat24 dense = F * P0 * F.transpose() + G * q.asDiagonal() * G.transpose();
    Mat24 P = P0;
    propagate_covariance(F, G, q, P);
    EXPECT_LT((P - dense).cwiseAbs().maxCoeff(), 1e-12 * dense.cwiseAbs().maxCoeff())
        << "trial " << trial;
    EXPECT_EQ(P, P.transpose());
  }
}

std::vector<ImuSample> constant_samples(StampNs t0, StampNs dt, int n, const Vec3& gyro,
                                        const Vec3& acc) {
  std::vector<ImuSample> s(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    s[static_cast<std::size_t>(i)] = ImuSample{t0 + i * dt, gyro, acc, false};
  }
  return s;
}

NavState level_state(StampNs stamp) {
  NavState x;
  x.stamp_ns = stamp;
  x.gravity = math::S2::create(Vec3(0.0, 0.0, -1.0), 9.81).value();
  return x;
}

/// Constant specific force, no rotation: the model is exact, and the last step is cut at the
/// target (not at the next sample).
TEST(ImuPropagator, ConstantAccelerationIsExactAndCutAtTarget) {
  const Vec3 acc(1.0, -2.0, 9.81 + 0.5);
  const auto samples = constant_samples(0, 10'000'000, 4, Vec3::Zero(), acc);
  NavState x = level_state(0);
  x.v_world = Vec3(0.3, 0.0, 0.0);
  Mat24 P = Mat24::Identity() * 1e-4;
  ImuPropagator prop(ImuNoiseConfig{});
  const StampNs target = 25'000'000;
  ASSERT_TRUE(prop.propagate(x, P, samples, target).has_value());
  const double t = to_seconds(target);
  const Vec3 a_world = acc + Vec3(0, 0, -9.81);
  EXPECT_EQ(x.stamp_ns, target);
  EXPECT_LT((x.p_world_imu - (Vec3(0.3, 0, 0) * t + 0.5 * a_world * t * t)).norm(), 1e-12);
  EXPECT_LT((x.v_world - (Vec3(0.3, 0, 0) + a_world * t)).norm(), 1e-12);
  const auto trace = prop.trace();
  ASSERT_EQ(trace.size(), 4U);  // 0, 10, 20 ms and the target
  EXPECT_EQ(trace[0].stamp_ns, 0);
  EXPECT_EQ(trace[2].stamp_ns, 20'000'000);
  EXPECT_EQ(trace[3].stamp_ns, target);
  EXPECT_LT((trace[3].p_world_imu - x.p_world_imu).norm(), 1e-15);
  EXPECT_LT((trace[1].acc_world_mps2 - a_world).norm(), 1e-12);
}

/// A linear ramp of the specific force between samples: the midpoint rule integrates the
/// velocity exactly, also on a step cut inside a sample interval.
TEST(ImuPropagator, MidpointRuleIntegratesLinearRampExactly) {
  std::vector<ImuSample> samples;
  const Vec3 jerk(2.0, 1.0, -0.5);  // [m/s^3]
  for (int i = 0; i < 5; ++i) {
    const double t = 0.01 * i;
    samples.push_back(ImuSample{i * 10'000'000, Vec3::Zero(), Vec3(0, 0, 9.81) + jerk * t, false});
  }
  NavState x = level_state(3'000'000);
  const StampNs target = 37'000'000;
  ASSERT_TRUE(ImuPropagator::propagate_mean(x, samples, target).has_value());
  const double t0 = 0.003;
  const double t1 = 0.037;
  const Vec3 v_expected = 0.5 * jerk * (t1 * t1 - t0 * t0);
  EXPECT_LT((x.v_world - v_expected).norm(), 1e-12);
}

/// Noiseless simulated IMU on an aggressive hand-held motion: the propagated mean follows the
/// ground truth closely over a LiDAR-scan-length interval.
TEST(ImuPropagator, FollowsGroundTruthWithPerfectImu) {
  sim::MotionConfig mc;
  mc.kind = sim::MotionKind::kHandheld;
  mc.duration_s = 6.0;
  const sim::Trajectory traj = sim::make_motion(mc);
  sim::ImuModel model;
  model.rate_hz = 400.0;
  model.gyro_noise_density = 0.0;
  model.accel_noise_density = 0.0;
  model.gyro_bias_random_walk = 0.0;
  model.accel_bias_random_walk = 0.0;
  model.gravity_mps2 = 9.80665;
  const sim::ImuSimulation imu = sim::simulate_imu(traj, model, 1);
  ASSERT_FALSE(imu.samples.empty());
  const StampNs t0 = 3 * kNsPerSecond + 1'234'567;
  const StampNs t1 = t0 + 100'000'000;
  const sim::KinematicState k0 = traj.evaluate(t0);
  const sim::KinematicState k1 = traj.evaluate(t1);
  NavState x;
  x.stamp_ns = t0;
  x.R_world_imu = k0.q_world_body.toRotationMatrix();
  x.p_world_imu = k0.p_world;
  x.v_world = k0.v_world;
  x.gravity = math::S2::create(Vec3(0, 0, -1), 9.80665).value();
  Mat24 P = Mat24::Zero();
  ImuPropagator prop(ImuNoiseConfig{});
  ASSERT_TRUE(prop.propagate(x, P, imu.samples, t1).has_value());
  const double rot_err = math::boxminus(x.R_world_imu, k1.q_world_body.toRotationMatrix()).norm();
  const double pos_err = (x.p_world_imu - k1.p_world).norm();
  const double vel_err = (x.v_world - k1.v_world).norm();
  // Motion over the 0.1 s: this is not a trivially small interval.
  EXPECT_GT((k1.p_world - k0.p_world).norm(), 0.03);
  EXPECT_GT((k1.q_world_body.angularDistance(k0.q_world_body)), 0.05);
  EXPECT_LT(rot_err, 2e-4);
  EXPECT_LT(pos_err, 5e-4);
  EXPECT_LT(vel_err, 2e-2);
  std::cout << "0.1 s handheld: rot err " << rot_err << " rad, pos err " << pos_err
            << " m, vel err " << vel_err << " m/s\n";
}

TEST(ImuPropagator, CovarianceGrowsAndSaturationInflatesIt) {
  const Vec3 gyro(0.3, -0.2, 0.5);
  const Vec3 acc(0.5, 0.2, 9.9);
  auto samples = constant_samples(0, 5'000'000, 21, gyro, acc);
  ImuNoiseConfig cfg;
  ImuPropagator prop(cfg);
  NavState x = level_state(0);
  Mat24 P = Mat24::Identity() * 1e-6;
  ASSERT_TRUE(prop.propagate(x, P, samples, 100'000'000).has_value());
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat24>(P).eigenvalues().minCoeff(), 0.0);
  const double vel_trace = P.block<3, 3>(ErrIdx::kVel, ErrIdx::kVel).trace();
  EXPECT_GT(vel_trace, 3e-6);
  // Velocity variance from accelerometer noise alone is ~ acc_cov * dt^2 * n per axis.
  const double expected_vel_var = cfg.acc_cov * 0.005 * 0.005 * 20;
  EXPECT_GT(P(ErrIdx::kVel + 2, ErrIdx::kVel + 2), expected_vel_var);

  for (ImuSample& s : samples) s.saturated = true;
  NavState xs = level_state(0);
  Mat24 Ps = Mat24::Identity() * 1e-6;
  ASSERT_TRUE(prop.propagate(xs, Ps, samples, 100'000'000).has_value());
  const double vel_trace_saturated = Ps.block<3, 3>(ErrIdx::kVel, ErrIdx::kVel).trace();
  EXPECT_GT(vel_trace_saturated, 10.0 * vel_trace);
  // The mean does not depend on the noise.
  EXPECT_LT(boxminus(xs, x).norm(), 1e-15);
}

TEST(ImuPropagator, MeanOnlyMatchesFullPropagation) {
  std::mt19937_64 rng(22);
  std::vector<ImuSample> samples;
  for (int i = 0; i < 30; ++i) {
    samples.push_back(ImuSample{1'000'000'000'000'000'000 + i * 2'500'000, random_vec<3>(rng, 1.0),
                                random_vec<3>(rng, 3.0) + Vec3(0, 0, 9.8), false});
  }
  NavState x = level_state(samples[2].stamp_ns + 1'000'000);
  x.bg = Vec3(0.01, 0.02, -0.01);
  NavState y = x;
  Mat24 P = Mat24::Identity();
  ImuPropagator prop(ImuNoiseConfig{});
  const StampNs target = samples[25].stamp_ns + 700'000;
  ASSERT_TRUE(prop.propagate(x, P, samples, target).has_value());
  ASSERT_TRUE(ImuPropagator::propagate_mean(y, samples, target).has_value());
  EXPECT_EQ(boxminus(x, y).norm(), 0.0);
  EXPECT_EQ(y.stamp_ns, target);
}

TEST(ImuPropagator, BadInputIsRejectedAndStateUntouched) {
  auto samples = constant_samples(0, 5'000'000, 5, Vec3::Zero(), Vec3(0, 0, 9.81));
  ImuPropagator prop(ImuNoiseConfig{});
  NavState x = level_state(10'000'000);
  Mat24 P = Mat24::Identity();
  const NavState x0 = x;
  EXPECT_FALSE(prop.propagate(x, P, samples, 5'000'000).has_value());
  EXPECT_FALSE(prop.propagate(x, P, std::span<const ImuSample>{}, 20'000'000).has_value());
  std::swap(samples[1], samples[3]);
  const auto unsorted = prop.propagate(x, P, samples, 20'000'000);
  ASSERT_FALSE(unsorted.has_value());
  EXPECT_NE(unsorted.error().find("sorted"), std::string::npos);
  std::swap(samples[1], samples[3]);
  samples[2].accel_mps2.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(prop.propagate(x, P, samples, 20'000'000).has_value());
  EXPECT_EQ(x.stamp_ns, x0.stamp_ns);
  EXPECT_EQ(boxminus(x, x0).norm(), 0.0);
  EXPECT_EQ(P, Mat24::Identity());
}

}  // namespace
}  // namespace liod
