// TimeOffsetEstimator against rotations integrated exactly: a body turning with a time-varying
// rate omega(t), the gyro integrated over the interval the filter believes (shifted by the offset
// error), the scan registering the true orientation. Recovers the true offset from a wrong start
// (sign conventions end to end), ignores outlier scans, stays at the prior without rate changes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "liod/core/time_offset_estimator.hpp"
#include "liod/math/so3.hpp"

namespace liod {
namespace {

using math::Mat3;
using math::Vec3;

/// Body rate [rad/s] at time t [s]: walking-like oscillations on every axis.
Vec3 omega(double t) {
  return {0.3 * std::sin(2.0 * 3.0 * t) + 0.1, 0.4 * std::sin(2.0 * 4.1 * t + 1.0),
          0.25 * std::sin(2.0 * 1.3 * t + 2.0)};
}

/// Orientation change integrating omega from t0 to t1 (fine steps, midpoint rule).
Mat3 integrate(double t0, double t1) {
  Mat3 R = Mat3::Identity();
  const int n = 400;
  const double dt = (t1 - t0) / n;
  for (int i = 0; i < n; ++i) R = R * math::exp_so3(omega(t0 + (i + 0.5) * dt) * dt);
  return R;
}

struct Scenario {
  double c_true = -0.0155;  // LiDAR minus IMU clock [s]
  double noise_rad = 3e-4;
  double outlier_fraction = 0.0;
};

/// Feeds `scans` scan pairs at 10 Hz; the filter's offset is the estimator's own (as in
/// Odometry). Returns the estimator.
TimeOffsetEstimator run(const Scenario& s, int scans, std::uint64_t seed) {
  TimeOffsetEstimatorConfig cfg;
  cfg.initial_s = 0.0;
  TimeOffsetEstimator est(cfg);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double D_a = est.offset_s();
  for (int k = 0; k < scans; ++k) {
    const double t_a = 0.1 * k;
    const double t_b = t_a + 0.1;
    const double D_b = est.offset_s();
    // IMU time tau is LiDAR (true) time tau + c: the propagation from t_a - D_a to t_b - D_b
    // integrates the rates of true times [t_a - D_a + c, t_b - D_b + c].
    const double s0 = t_a - D_a + s.c_true;
    const double s1 = t_b - D_b + s.c_true;
    const Mat3 dR = integrate(s0, s1);
    // Prior: the registered orientation at t_a times the gyro's dR; truth: integrate(t_a, t_b).
    Vec3 y = math::log_so3(dR.transpose() * integrate(t_a, t_b));
    y += s.noise_rad * Vec3(n(rng), n(rng), n(rng));
    if (u(rng) < s.outlier_fraction) y += Vec3(0.015, -0.01, 0.005);
    EXPECT_TRUE(est.add(y, omega(s0), omega(s1), dR, D_a, D_b));
    D_a = D_b;
  }
  return est;
}

TEST(TimeOffsetEstimator, RecoversTheOffsetFromAWrongStart) {
  const Scenario s;
  const TimeOffsetEstimator est = run(s, 100, 1);
  EXPECT_NEAR(est.offset_s(), s.c_true, 2e-4);
  EXPECT_LT(est.std_s(), 1e-3);
  EXPECT_EQ(est.observations(), 100);
}

TEST(TimeOffsetEstimator, PositiveOffsetToo) {
  Scenario s;
  s.c_true = 0.022;
  EXPECT_NEAR(run(s, 100, 2).offset_s(), s.c_true, 2e-4);
}

TEST(TimeOffsetEstimator, OutlierScansDoNotPullTheEstimate) {
  Scenario s;
  s.outlier_fraction = 0.2;  // a fifth of the scans 19 mrad off
  EXPECT_NEAR(run(s, 200, 3).offset_s(), s.c_true, 5e-4);
}

TEST(TimeOffsetEstimator, NoRateChangeNoInformation) {
  TimeOffsetEstimatorConfig cfg;
  cfg.initial_s = -0.004;
  TimeOffsetEstimator est(cfg);
  const Vec3 w(0.2, 0.0, 0.1);  // constant rate: h = 0 whatever the offset
  for (int k = 0; k < 50; ++k) {
    ASSERT_TRUE(
        est.add(Vec3(1e-4, 0.0, 0.0), w, w, Mat3::Identity(), cfg.initial_s, cfg.initial_s));
  }
  EXPECT_DOUBLE_EQ(est.offset_s(), cfg.initial_s);
  EXPECT_NEAR(est.std_s(), cfg.prior_std_s, 1e-12);
}

TEST(TimeOffsetEstimator, NonFiniteInputIsIgnoredAndResetForgets) {
  TimeOffsetEstimator est;
  EXPECT_FALSE(est.add(Vec3(NAN, 0, 0), Vec3::Zero(), Vec3::UnitX(), Mat3::Identity(), 0, 0));
  EXPECT_EQ(est.observations(), 0);
  const Scenario s;
  TimeOffsetEstimator moved = run(s, 50, 4);
  EXPECT_LT(moved.offset_s(), -0.01);
  moved.reset();
  EXPECT_EQ(moved.offset_s(), 0.0);
  EXPECT_EQ(moved.observations(), 0);
}

}  // namespace
}  // namespace liod
