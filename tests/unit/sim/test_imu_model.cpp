#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "liod/math/so3.hpp"
#include "liod/sim/imu_model.hpp"
#include "liod/sim/trajectory.hpp"

namespace liod::sim {
namespace {

constexpr StampNs kMs = 1'000'000;

ImuModel noiseless_model(double rate_hz) {
  ImuModel m;
  m.rate_hz = rate_hz;
  m.gyro_noise_density = 0.0;
  m.accel_noise_density = 0.0;
  m.gyro_bias_random_walk = 0.0;
  m.accel_bias_random_walk = 0.0;
  return m;
}

Trajectory static_trajectory(double duration_s, const Eigen::Quaterniond& q) {
  const StampNs dt_ns = 100 * kMs;
  const auto n = static_cast<std::size_t>(std::llround(duration_s / to_seconds(dt_ns))) + 3;
  return Trajectory::from_control_poses(0, dt_ns, std::vector<Eigen::Quaterniond>(n, q),
                                        std::vector<Eigen::Vector3d>(n, Eigen::Vector3d::Zero()));
}

struct NavState {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

struct NavDerivative {
  Eigen::Vector4d dq = Eigen::Vector4d::Zero();  ///< quaternion coefficients (x, y, z, w)
  Eigen::Vector3d dv = Eigen::Vector3d::Zero();
  Eigen::Vector3d dp = Eigen::Vector3d::Zero();
};

/// Strapdown kinematics: q' = q (0, w/2), v' = R f + g, p' = v.
NavDerivative nav_derivative(const NavState& s, const Eigen::Vector3d& gyro,
                             const Eigen::Vector3d& accel, const Eigen::Vector3d& g) {
  NavDerivative d;
  d.dq = (s.q * Eigen::Quaterniond(0.0, 0.5 * gyro.x(), 0.5 * gyro.y(), 0.5 * gyro.z())).coeffs();
  d.dv = s.q.normalized() * accel + g;
  d.dp = s.v;
  return d;
}

NavState advance(const NavState& s, const NavDerivative& d, double h) {
  NavState out;
  out.q.coeffs() = s.q.coeffs() + h * d.dq;
  out.v = s.v + h * d.dv;
  out.p = s.p + h * d.dp;
  return out;
}

/// Classical RK4 over steps of two sample periods: samples k, k+1, k+2 are exactly the values at
/// the step's start, midpoint and end, so no interpolation error enters.
NavState integrate_rk4(NavState s, const std::vector<ImuSample>& samples,
                       const std::vector<Eigen::Vector3d>& gyro_bias,
                       const std::vector<Eigen::Vector3d>& accel_bias, std::size_t first,
                       std::size_t last, double period_s, double gravity) {
  const Eigen::Vector3d g(0.0, 0.0, -gravity);
  auto gyro = [&](std::size_t k) { return Eigen::Vector3d(samples[k].gyro_radps - gyro_bias[k]); };
  auto accel = [&](std::size_t k) {
    return Eigen::Vector3d(samples[k].accel_mps2 - accel_bias[k]);
  };
  const double h = 2.0 * period_s;
  for (std::size_t k = first; k + 2 <= last; k += 2) {
    const NavDerivative k1 = nav_derivative(s, gyro(k), accel(k), g);
    const NavDerivative k2 = nav_derivative(advance(s, k1, 0.5 * h), gyro(k + 1), accel(k + 1), g);
    const NavDerivative k3 = nav_derivative(advance(s, k2, 0.5 * h), gyro(k + 1), accel(k + 1), g);
    const NavDerivative k4 = nav_derivative(advance(s, k3, h), gyro(k + 2), accel(k + 2), g);
    s.q.coeffs() += h / 6.0 * (k1.dq + 2.0 * k2.dq + 2.0 * k3.dq + k4.dq);
    s.q.normalize();
    s.v += h / 6.0 * (k1.dv + 2.0 * k2.dv + 2.0 * k3.dv + k4.dv);
    s.p += h / 6.0 * (k1.dp + 2.0 * k2.dp + 2.0 * k3.dp + k4.dp);
  }
  return s;
}

NavState true_state(const Trajectory& traj, StampNs t) {
  const KinematicState k = traj.evaluate(t);
  return NavState{k.q_world_body, k.v_world, k.p_world};
}

struct IntegrationResult {
  double position_error_m = 0.0;
  double rotation_error_rad = 0.0;
  double max_specific_force_mps2 = 0.0;
};

/// Integrates 5 s of handheld motion (from t = 20 s, well past the fade-in) at 400 Hz.
IntegrationResult integrate_handheld_window(const ImuModel& model, std::uint64_t seed) {
  const Trajectory traj = make_motion({MotionKind::kHandheld, 1, 30.0});
  const ImuSimulation sim = simulate_imu(traj, model, seed);
  const double period_s = 1.0 / model.rate_hz;
  const auto first = static_cast<std::size_t>(std::llround(20.0 * model.rate_hz));
  const auto last = static_cast<std::size_t>(std::llround(25.0 * model.rate_hz));
  const StampNs t_first = sim.samples[first].stamp_ns;
  const StampNs t_last = sim.samples[last].stamp_ns;
  EXPECT_EQ(t_last - t_first, 5 * kNsPerSecond);
  const NavState end = integrate_rk4(true_state(traj, t_first), sim.samples, sim.gyro_bias,
                                     sim.accel_bias, first, last, period_s, model.gravity_mps2);
  const NavState truth = true_state(traj, t_last);
  IntegrationResult r;
  r.position_error_m = (end.p - truth.p).norm();
  r.rotation_error_rad = math::log_quat(truth.q.conjugate() * end.q).norm();
  for (std::size_t k = first; k <= last; ++k) {
    r.max_specific_force_mps2 =
        std::max(r.max_specific_force_mps2, (sim.samples[k].accel_mps2 - sim.accel_bias[k]).norm());
  }
  return r;
}

TEST(ImuModel, NoiselessIntegrationReproducesGroundTruth) {
  ImuModel model = noiseless_model(400.0);
  const IntegrationResult exact = integrate_handheld_window(model, 1);
  // Constant biases, removed with the recorded values, must not change the result.
  model.gyro_bias_initial = Eigen::Vector3d(0.01, -0.02, 0.005);
  model.accel_bias_initial = Eigen::Vector3d(0.1, 0.05, -0.2);
  const IntegrationResult biased = integrate_handheld_window(model, 1);
  std::printf("noiseless 5 s handheld @400 Hz: position error %.3g m, rotation error %.3g rad\n",
              exact.position_error_m, exact.rotation_error_rad);
  EXPECT_LT(exact.position_error_m, 1e-4);
  EXPECT_LT(exact.rotation_error_rad, 1e-6);
  EXPECT_LT(biased.position_error_m, 1e-4);
  EXPECT_LT(biased.rotation_error_rad, 1e-6);
}

TEST(ImuModel, NoisyIntegrationErrorWithinNoiseBudget) {
  ImuModel model;
  model.rate_hz = 400.0;
  model.gyro_bias_initial = Eigen::Vector3d(0.003, -0.002, 0.001);
  model.accel_bias_initial = Eigen::Vector3d(0.05, -0.03, 0.08);
  const double T = 5.0;
  // Per-axis 1-sigma growth over T with biases removed: angle random walk dens_g sqrt(T); its
  // effect on position through the specific force, |f| dens_g T^(5/2) / sqrt(20); velocity
  // random walk from accel noise, dens_a T^(3/2) / sqrt(3). The Simpson weights of RK4 raise
  // the variance by 10/9; the bound is 5 sigma on the 3-D norm (with the peak |f|).
  double worst_ratio_p = 0.0;
  double worst_ratio_r = 0.0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const IntegrationResult r = integrate_handheld_window(model, seed);
    const double inflate = std::sqrt(10.0 / 9.0);
    const double sigma_r = inflate * model.gyro_noise_density * std::sqrt(T);
    const double sigma_p_gyro = inflate * r.max_specific_force_mps2 * model.gyro_noise_density *
                                std::pow(T, 2.5) / std::sqrt(20.0);
    const double sigma_p_accel =
        inflate * model.accel_noise_density * std::pow(T, 1.5) / std::sqrt(3.0);
    const double sigma_p = std::hypot(sigma_p_gyro, sigma_p_accel);
    std::printf(
        "noisy seed %llu: position error %.4f m (sigma/axis %.4f), rotation error %.2e rad "
        "(sigma/axis %.2e)\n",
        static_cast<unsigned long long>(seed), r.position_error_m, sigma_p, r.rotation_error_rad,
        sigma_r);
    EXPECT_LT(r.position_error_m, 5.0 * sigma_p);
    EXPECT_LT(r.rotation_error_rad, 5.0 * sigma_r);
    worst_ratio_p = std::max(worst_ratio_p, r.position_error_m / sigma_p);
    worst_ratio_r = std::max(worst_ratio_r, r.rotation_error_rad / sigma_r);
  }
  // The noise is really there: at least one run shows an error of a good fraction of sigma.
  EXPECT_GT(worst_ratio_p, 0.1);
  EXPECT_GT(worst_ratio_r, 0.1);
}

TEST(ImuModel, MeasurementModelMatchesKinematics) {
  ImuModel model = noiseless_model(250.0);
  model.gyro_bias_initial = Eigen::Vector3d(0.01, -0.02, 0.03);
  model.accel_bias_initial = Eigen::Vector3d(-0.1, 0.2, 0.3);
  model.gravity_mps2 = 9.81;
  const Trajectory traj = make_motion({MotionKind::kWalk, 4, 6.0});
  const ImuSimulation sim = simulate_imu(traj, model, 1);
  ASSERT_FALSE(sim.samples.empty());
  for (std::size_t k = 0; k < sim.samples.size(); k += 37) {
    const KinematicState s = traj.evaluate(sim.samples[k].stamp_ns);
    const Eigen::Vector3d f =
        s.q_world_body.conjugate() * (s.a_world + Eigen::Vector3d(0.0, 0.0, 9.81));
    EXPECT_LT((sim.samples[k].gyro_radps - s.omega_body - model.gyro_bias_initial).norm(), 1e-12);
    EXPECT_LT((sim.samples[k].accel_mps2 - f - model.accel_bias_initial).norm(), 1e-12);
    EXPECT_EQ(sim.gyro_bias[k], model.gyro_bias_initial);
    EXPECT_FALSE(sim.samples[k].saturated);
  }
  // At rest with the body z axis up the accelerometer reads +g on z.
  const ImuSimulation rest = simulate_imu(static_trajectory(1.0, Eigen::Quaterniond::Identity()),
                                          noiseless_model(100.0), 1);
  EXPECT_LT((rest.samples.front().accel_mps2 - Eigen::Vector3d(0.0, 0.0, kStandardGravity)).norm(),
            1e-12);
}

TEST(ImuModel, SampleCountStampsAndClockOffset) {
  ImuModel model = noiseless_model(300.0);  // period 3.333... ms: stamps must round, not drift
  model.clock_offset_s = 0.0123;
  const StampNs epoch_ns = 1'400'000'000'000'000'000;
  const Trajectory traj = static_trajectory(5.0, Eigen::Quaterniond::Identity()).shifted(epoch_ns);
  ASSERT_EQ(traj.end_ns() - traj.start_ns(), 5 * kNsPerSecond);
  const ImuSimulation sim = simulate_imu(traj, model, 3);
  ASSERT_EQ(sim.samples.size(), 1501u);  // 5 s * 300 Hz + 1
  EXPECT_EQ(sim.gyro_bias.size(), sim.samples.size());
  EXPECT_EQ(sim.accel_bias.size(), sim.samples.size());
  const StampNs offset_ns = 12'300'000;
  for (std::size_t k = 0; k < sim.samples.size(); ++k) {
    const auto expected = traj.start_ns() + offset_ns +
                          static_cast<StampNs>(std::llround(static_cast<double>(k) * 1e9 / 300.0));
    ASSERT_EQ(sim.samples[k].stamp_ns, expected) << k;
  }
  EXPECT_EQ(sim.samples.back().stamp_ns, traj.end_ns() + offset_ns);
  EXPECT_TRUE(simulate_imu(Trajectory{}, model, 1).samples.empty());
  ImuModel bad = model;
  bad.rate_hz = 0.0;
  EXPECT_TRUE(simulate_imu(traj, bad, 1).samples.empty());
}

TEST(ImuModel, DeterministicForSeed) {
  const Trajectory traj = make_motion({MotionKind::kHandheld, 2, 3.0});
  const ImuModel model;
  const ImuSimulation a = simulate_imu(traj, model, 5);
  const ImuSimulation b = simulate_imu(traj, model, 5);
  const ImuSimulation c = simulate_imu(traj, model, 6);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  bool differs = false;
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    EXPECT_EQ(a.samples[k].gyro_radps, b.samples[k].gyro_radps);
    EXPECT_EQ(a.samples[k].accel_mps2, b.samples[k].accel_mps2);
    EXPECT_EQ(a.accel_bias[k], b.accel_bias[k]);
    differs = differs || a.samples[k].gyro_radps != c.samples[k].gyro_radps;
  }
  EXPECT_TRUE(differs);
}

TEST(ImuModel, WhiteNoiseStatisticsMatchDensity) {
  ImuModel model;
  model.rate_hz = 400.0;
  model.gyro_bias_random_walk = 0.0;
  model.accel_bias_random_walk = 0.0;
  const Trajectory traj = static_trajectory(50.0, Eigen::Quaterniond::Identity());
  const ImuSimulation sim = simulate_imu(traj, model, 11);
  const double n = static_cast<double>(sim.samples.size());
  ASSERT_GT(n, 20000.0);
  Eigen::Vector3d g_mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero();
  for (const ImuSample& s : sim.samples) {
    g_mean += s.gyro_radps / n;
    a_mean += s.accel_mps2 / n;
  }
  Eigen::Vector3d g_var = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_var = Eigen::Vector3d::Zero();
  for (const ImuSample& s : sim.samples) {
    g_var += (s.gyro_radps - g_mean).cwiseAbs2() / (n - 1.0);
    a_var += (s.accel_mps2 - a_mean).cwiseAbs2() / (n - 1.0);
  }
  const double g_sigma = model.gyro_noise_density * std::sqrt(model.rate_hz);
  const double a_sigma = model.accel_noise_density * std::sqrt(model.rate_hz);
  // The std estimate has a relative standard error 1/sqrt(2n) ~ 0.5 %; 5 % is far outside it.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(g_var[i]) / g_sigma, 1.0, 0.05) << i;
    EXPECT_NEAR(std::sqrt(a_var[i]) / a_sigma, 1.0, 0.05) << i;
    EXPECT_LT(std::abs(g_mean[i]), 5.0 * g_sigma / std::sqrt(n));
  }
  EXPECT_NEAR(a_mean.z(), kStandardGravity, 5.0 * a_sigma / std::sqrt(n));
}

TEST(ImuModel, BiasRandomWalkVarianceGrowsLinearly) {
  ImuModel model;
  model.rate_hz = 100.0;
  model.gyro_noise_density = 0.0;
  model.accel_noise_density = 0.0;
  const double T = 10.0;
  const Trajectory traj = static_trajectory(T, Eigen::Quaterniond::Identity());
  // Var(b(t) - b(0)) = walk^2 t per axis; estimated at t = T/2 and T over 300 runs x 3 axes
  // (relative standard error of a variance from 900 values: sqrt(2/900) ~ 4.7 %).
  constexpr int kRuns = 300;
  const std::size_t half = 500;
  const std::size_t full = 1000;
  double g_half = 0.0;
  double g_full = 0.0;
  double a_full = 0.0;
  for (int r = 0; r < kRuns; ++r) {
    const ImuSimulation sim = simulate_imu(traj, model, 1000 + static_cast<std::uint64_t>(r));
    ASSERT_EQ(sim.samples.size(), full + 1);
    g_half += (sim.gyro_bias[half] - sim.gyro_bias[0]).squaredNorm();
    g_full += (sim.gyro_bias[full] - sim.gyro_bias[0]).squaredNorm();
    a_full += (sim.accel_bias[full] - sim.accel_bias[0]).squaredNorm();
    // No white noise here, so the sample carries exactly the current bias.
    EXPECT_LT((sim.samples[full].gyro_radps - sim.gyro_bias[full]).norm(), 1e-15);
  }
  const double values = 3.0 * kRuns;
  const double g_rw2 = model.gyro_bias_random_walk * model.gyro_bias_random_walk;
  const double a_rw2 = model.accel_bias_random_walk * model.accel_bias_random_walk;
  EXPECT_NEAR(g_half / values / (g_rw2 * T / 2.0), 1.0, 0.15);
  EXPECT_NEAR(g_full / values / (g_rw2 * T), 1.0, 0.15);
  EXPECT_NEAR(a_full / values / (a_rw2 * T), 1.0, 0.15);
}

TEST(ImuModel, SaturationClampsAndFlags) {
  ImuModel model = noiseless_model(200.0);
  model.gyro_range_radps = 1.5;
  model.accel_range_mps2 = 12.0;
  const Trajectory traj = make_motion({MotionKind::kHandheld, 1, 20.0});
  const ImuSimulation sim = simulate_imu(traj, model, 1);
  std::size_t flagged = 0;
  for (const ImuSample& s : sim.samples) {
    const KinematicState k = traj.evaluate(s.stamp_ns);
    const Eigen::Vector3d f =
        k.q_world_body.conjugate() * (k.a_world + Eigen::Vector3d(0.0, 0.0, kStandardGravity));
    const bool expected =
        k.omega_body.cwiseAbs().maxCoeff() > 1.5 || f.cwiseAbs().maxCoeff() > 12.0;
    EXPECT_EQ(s.saturated, expected);
    EXPECT_LE(s.gyro_radps.cwiseAbs().maxCoeff(), 1.5);
    EXPECT_LE(s.accel_mps2.cwiseAbs().maxCoeff(), 12.0);
    if (s.saturated) ++flagged;
  }
  EXPECT_GT(flagged, 10u);
  EXPECT_LT(flagged, sim.samples.size());
  model.gyro_range_radps = 0.0;
  model.accel_range_mps2 = 0.0;
  const ImuSimulation unlimited = simulate_imu(traj, model, 1);
  EXPECT_TRUE(std::none_of(unlimited.samples.begin(), unlimited.samples.end(),
                           [](const ImuSample& s) { return s.saturated; }));
}

}  // namespace
}  // namespace liod::sim
