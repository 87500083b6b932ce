#pragma once
/// @file math_test_utils.hpp
/// Shared helpers of the math unit tests: seeded random vectors, the angles at which the SO(3)
/// formulas switch branch or become singular, and long-double reference formulas (independent of
/// the library's code paths: series evaluated to convergence, half-angle closed forms).

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "liod/math/so3.hpp"

namespace liod::math::test {

using Vec3L = Eigen::Matrix<long double, 3, 1>;
using Mat3L = Eigen::Matrix<long double, 3, 3>;

inline constexpr double kPi = std::numbers::pi;

/// A seeded generator (every test uses its own fixed seed).
inline std::mt19937_64 make_rng(std::uint64_t seed) {
  return std::mt19937_64(seed);
}

/// Uniformly distributed unit vector.
inline Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec3 v;
  do {
    v = Vec3(n(rng), n(rng), n(rng));
  } while (v.norm() < 1e-3);
  return v.normalized();
}

/// Uniform in [lo, hi).
inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

/// Random vector with independent N(0, sigma^2) entries.
template <int kN>
Eigen::Matrix<double, kN, 1> random_normal(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  Eigen::Matrix<double, kN, 1> v;
  for (int i = 0; i < kN; ++i) v(i) = n(rng);
  return v;
}

/// Rotation angles [rad] at which the closed forms switch branch or degenerate, plus generic ones.
inline std::vector<double> special_angles() {
  return {0.0,
          1e-12,
          1e-8,
          std::nextafter(kSmallAngle, 0.0),
          kSmallAngle,
          std::nextafter(kSmallAngle, 1.0),
          kSmallAngle * (1.0 - 1e-9),
          kSmallAngle * (1.0 + 1e-9),
          1e-4,
          1e-3,
          0.3,
          1.0,
          2.0,
          3.0,
          kPi - 1e-6,
          kPi - 1e-9,
          kPi};
}

/// Axes used at every special angle: the coordinate axes, a diagonal and a few random ones.
inline std::vector<Vec3> test_axes(std::uint64_t seed) {
  std::vector<Vec3> axes = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ(),
                            Vec3(1.0, 1.0, 1.0).normalized(), Vec3(-1.0, 0.5, 2.0).normalized()};
  auto rng = make_rng(seed);
  for (int i = 0; i < 3; ++i) axes.push_back(random_unit(rng));
  return axes;
}

/// Largest absolute entry.
template <typename Derived>
double max_abs(const Eigen::MatrixBase<Derived>& m) {
  return static_cast<double>(m.cwiseAbs().maxCoeff());
}

// ---- long-double references -----------------------------------------------------------------

/// sin(t)/t.
inline long double sinc_ref(long double t) {
  if (t < 0.5L) {
    long double term = 1.0L;
    long double sum = 1.0L;
    for (int k = 1; k < 30; ++k) {
      term *= -t * t / static_cast<long double>((2 * k) * (2 * k + 1));
      sum += term;
    }
    return sum;
  }
  return std::sin(t) / t;
}

/// (1 - cos t) / t^2 = sinc(t/2)^2 / 2.
inline long double one_minus_cos_over_t2_ref(long double t) {
  const long double s = sinc_ref(0.5L * t);
  return 0.5L * s * s;
}

/// (t - sin t) / t^3.
inline long double t_minus_sin_over_t3_ref(long double t) {
  if (t < 0.5L) {
    long double term = 1.0L / 6.0L;
    long double sum = term;
    for (int k = 1; k < 30; ++k) {
      term *= -t * t / static_cast<long double>((2 * k + 2) * (2 * k + 3));
      sum += term;
    }
    return sum;
  }
  return (t - std::sin(t)) / (t * t * t);
}

inline Mat3L hat_ref(const Vec3L& v) {
  Mat3L m;
  m << 0.0L, -v.z(), v.y(), v.z(), 0.0L, -v.x(), -v.y(), v.x(), 0.0L;
  return m;
}

/// Rodrigues' formula in long double.
inline Mat3L exp_ref(const Vec3& phi_d) {
  const Vec3L phi = phi_d.cast<long double>();
  const long double t = phi.norm();
  const Mat3L K = hat_ref(phi);
  return Mat3L::Identity() + sinc_ref(t) * K + one_minus_cos_over_t2_ref(t) * K * K;
}

/// Right Jacobian in long double.
inline Mat3L right_jacobian_ref(const Vec3& phi_d) {
  const Vec3L phi = phi_d.cast<long double>();
  const long double t = phi.norm();
  const Mat3L K = hat_ref(phi);
  return Mat3L::Identity() - one_minus_cos_over_t2_ref(t) * K + t_minus_sin_over_t3_ref(t) * K * K;
}

/// Inverse right Jacobian as the long-double matrix inverse of right_jacobian_ref.
inline Mat3L right_jacobian_inv_ref(const Vec3& phi) {
  return right_jacobian_ref(phi).inverse();
}

/// Difference between a double matrix and a long-double reference, as double.
inline double max_abs_diff(const Mat3& a, const Mat3L& ref) {
  return static_cast<double>((a.cast<long double>() - ref).cwiseAbs().maxCoeff());
}

}  // namespace liod::math::test
