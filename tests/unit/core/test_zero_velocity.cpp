// Zero-velocity detection and update (zero_velocity.hpp): the detector against IMU samples of a
// body at rest with sensor noise, turning slowly, accelerating smoothly, vibrating, saturated or
// with a gyro bias the state knows; the update against the textbook Kalman update written out
// with a full 24-dimensional H and an explicit inverse.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>
#include <vector>

#include "liod/core/zero_velocity.hpp"
#include "liod/math/so3.hpp"

namespace liod {
namespace {

using math::Vec3;

constexpr double kG = 9.80665;

/// A level state at rest with gravity (0, 0, -g).
NavState level_state() {
  NavState x;
  x.gravity = math::S2(Vec3(0.0, 0.0, -kG));
  return x;
}

/// 20 samples (a 10 Hz sweep at 200 Hz) of a level body: specific force (0, 0, g) + accel_world,
/// rate omega, white noise of the simulator's densities (1.7e-4 rad/s/sqrt(Hz), 2e-3
/// m/s^2/sqrt(Hz) at 200 Hz) times noise_scale, plus a vibration of std vibration per axis.
std::vector<ImuSample> sweep(const Vec3& omega, const Vec3& accel_world, double noise_scale = 1.0,
                             double vibration = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const double gyro_sigma = 1.7e-4 * std::sqrt(200.0) * noise_scale;
  const double accel_sigma = 2.0e-3 * std::sqrt(200.0) * noise_scale;
  std::vector<ImuSample> out(20);
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k].stamp_ns = static_cast<StampNs>(k) * 5'000'000;
    out[k].gyro_radps = omega + gyro_sigma * Vec3(n(rng), n(rng), n(rng));
    const double a = std::sqrt(accel_sigma * accel_sigma + vibration * vibration);
    out[k].accel_mps2 = Vec3(0.0, 0.0, kG) + accel_world + a * Vec3(n(rng), n(rng), n(rng));
  }
  return out;
}

TEST(ZeroVelocity, DetectsRestAndNothingElse) {
  const UpdateConfig c;
  const NavState x = level_state();
  for (unsigned seed = 1; seed <= 20; ++seed) {
    EXPECT_TRUE(imu_stationary(sweep(Vec3::Zero(), Vec3::Zero(), 1.0, 0.0, seed), x, c)) << seed;
  }
  // Turning slowly (0.05 rad/s yaw), accelerating smoothly (0.5 m/s^2 forward, no vibration),
  // vibrating (0.3 m/s^2 per axis), braking gently (0.2 m/s^2).
  EXPECT_FALSE(imu_stationary(sweep(Vec3(0.0, 0.0, 0.05), Vec3::Zero()), x, c));
  EXPECT_FALSE(imu_stationary(sweep(Vec3::Zero(), Vec3(0.5, 0.0, 0.0)), x, c));
  EXPECT_FALSE(imu_stationary(sweep(Vec3::Zero(), Vec3::Zero(), 1.0, 0.3), x, c));
  EXPECT_FALSE(imu_stationary(sweep(Vec3::Zero(), Vec3(-0.2, 0.0, 0.0)), x, c));
  // Too few samples; a saturated one.
  std::vector<ImuSample> few = sweep(Vec3::Zero(), Vec3::Zero());
  few.resize(kMinZeroVelocitySamples - 1);
  EXPECT_FALSE(imu_stationary(few, x, c));
  std::vector<ImuSample> clipped = sweep(Vec3::Zero(), Vec3::Zero());
  clipped[7].saturated = true;
  EXPECT_FALSE(imu_stationary(clipped, x, c));
}

TEST(ZeroVelocity, UsesTheStatesBiasesAndAttitude) {
  const UpdateConfig c;
  // A gyro bias of 0.05 rad/s: at rest only once the state knows it.
  NavState x = level_state();
  const std::vector<ImuSample> biased = sweep(Vec3(0.05, -0.03, 0.02), Vec3::Zero());
  EXPECT_FALSE(imu_stationary(biased, x, c));
  x.bg = Vec3(0.05, -0.03, 0.02);
  EXPECT_TRUE(imu_stationary(biased, x, c));
  // A body pitched 10 degrees at rest measures gravity rotated: at rest with that attitude, not
  // with a level one (0.17 g of apparent acceleration).
  const math::Mat3 R = math::exp_so3(Vec3(0.0, 10.0 * 3.14159265358979323846 / 180.0, 0.0));
  std::vector<ImuSample> pitched = sweep(Vec3::Zero(), Vec3::Zero());
  for (ImuSample& s : pitched) s.accel_mps2 = R.transpose() * s.accel_mps2;
  EXPECT_FALSE(imu_stationary(pitched, level_state(), c));
  NavState xp = level_state();
  xp.R_world_imu = R;
  EXPECT_TRUE(imu_stationary(pitched, xp, c));
}

TEST(ZeroVelocity, UpdateIsTheKalmanUpdateOfVelocity) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    // A random covariance with strong position-velocity-bias correlations.
    Mat24 A;
    for (int i = 0; i < 24; ++i) {
      for (int j = 0; j < 24; ++j) A(i, j) = 0.1 * n(rng);
    }
    const Mat24 P = A * A.transpose() + 1e-4 * Mat24::Identity();
    NavState x = level_state();
    x.p_world_imu = Vec3(1.0, 2.0, 3.0);
    x.v_world = Vec3(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng));
    x.ba = Vec3(0.01, -0.02, 0.03);
    const double sigma = 0.01;

    // Textbook: H selects the velocity, z = 0 - v, K = P H^T (H P H^T + R)^-1.
    Eigen::Matrix<double, 3, 24> H = Eigen::Matrix<double, 3, 24>::Zero();
    H.block<3, 3>(0, ErrIdx::kVel).setIdentity();
    const Eigen::Matrix3d S = H * P * H.transpose() + sigma * sigma * Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, 24, 3> K = P * H.transpose() * S.inverse();
    const Vec24 dx = K * (-x.v_world);
    const Mat24 P_expected = (Mat24::Identity() - K * H) * P;
    const NavState x_expected = boxplus(x, dx);

    NavState xu = x;
    Mat24 Pu = P;
    zero_velocity_update(xu, Pu, sigma);
    EXPECT_LT((xu.v_world - x_expected.v_world).norm(), 1e-9) << trial;
    EXPECT_LT((xu.p_world_imu - x_expected.p_world_imu).norm(), 1e-9) << trial;
    EXPECT_LT((xu.ba - x_expected.ba).norm(), 1e-9) << trial;
    EXPECT_LT((xu.bg - x_expected.bg).norm(), 1e-9) << trial;
    EXPECT_LT((Pu - P_expected).cwiseAbs().maxCoeff(), 1e-9 * P.cwiseAbs().maxCoeff()) << trial;
    // The velocity ends near zero (its prior variance dwarfs 1e-4) and its variance shrinks.
    EXPECT_LT(xu.v_world.norm(), 0.1 * x.v_world.norm() + 1e-6) << trial;
    const double var_after = Pu.block<3, 3>(ErrIdx::kVel, ErrIdx::kVel).trace();
    const double var_before = P.block<3, 3>(ErrIdx::kVel, ErrIdx::kVel).trace();
    EXPECT_LT(var_after, var_before) << trial;
    EXPECT_TRUE(Pu.isApprox(Pu.transpose(), 1e-12));
  }
}

}  // namespace
}  // namespace liod
