#include <gtest/gtest.h>

#include <cmath>

#include "liod/math/numeric_diff.hpp"
#include "unit/math/math_test_utils.hpp"

namespace liod::math {
namespace {

using test::max_abs;

TEST(NumericDiff, MatchesAHandDerivedJacobian) {
  // f(x) = (x0 x1, sin x2, x0^2 + exp x1).
  const auto f = [](const Vec3& x) {
    return Vec3(x(0) * x(1), std::sin(x(2)), x(0) * x(0) + std::exp(x(1)));
  };
  const Vec3 x(0.7, -0.3, 1.2);
  Mat3 expected;
  expected << x(1), x(0), 0.0, 0.0, 0.0, std::cos(x(2)), 2.0 * x(0), std::exp(x(1)), 0.0;
  EXPECT_LT(max_abs(numeric_jacobian(f, x) - expected), 1e-9);
}

TEST(NumericDiff, IsCentral) {
  // For x^3 the central difference is exactly 3 x^2 + h^2 (a forward one would add 3 x h).
  const auto f = [](const Eigen::Matrix<double, 1, 1>& x) {
    return Eigen::Matrix<double, 1, 1>(x(0) * x(0) * x(0));
  };
  const double h = 1e-2;
  const auto J = numeric_jacobian(f, Eigen::Matrix<double, 1, 1>(1.0), h);
  EXPECT_NEAR(J(0, 0), 3.0 + h * h, 1e-12);
}

TEST(NumericDiff, DynamicSizes) {
  const auto f = [](const Eigen::VectorXd& x) {
    Eigen::VectorXd y(2);
    y << x.sum(), x.squaredNorm();
    return y;
  };
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(5, -1.0, 1.0);
  const Eigen::MatrixXd J = numeric_jacobian(f, x);
  ASSERT_EQ(J.rows(), 2);
  ASSERT_EQ(J.cols(), 5);
  EXPECT_LT(max_abs(J.row(0) - Eigen::RowVectorXd::Ones(5)), 1e-9);
  EXPECT_LT(max_abs(J.row(1) - 2.0 * x.transpose()), 1e-9);
}

TEST(NumericDiff, ManifoldWithEuclideanOpsIsTheVectorJacobian) {
  const auto f = [](const Vec3& x) { return Vec3(x.cwiseProduct(x) + Vec3(x(2), x(0), x(1))); };
  const Vec3 x(0.1, 2.0, -1.5);
  const Mat3 J_vec = numeric_jacobian(f, x);
  const Mat3 J_man = numeric_jacobian_manifold<3>(f, x, EuclideanPlus{}, EuclideanMinus{});
  EXPECT_LT(max_abs(J_vec - J_man), 1e-9);
}

TEST(NumericDiff, So3InverseMapHasJacobianMinusR) {
  // (R exp(d))^T = R^T exp(-R d): the Jacobian of R -> R^T is -R (right perturbations).
  auto rng = test::make_rng(1);
  for (int i = 0; i < 20; ++i) {
    const Mat3 R = exp_so3(3.0 * test::random_unit(rng));
    const auto inverse = [](const Mat3& A) { return Mat3(A.transpose()); };
    const Mat3 J = numeric_jacobian_manifold<3>(inverse, R, So3Plus{}, So3Minus{});
    EXPECT_LT(max_abs(J + R), 1e-8);
  }
}

TEST(NumericDiff, S2IdentityMapHasIdentityJacobian) {
  const S2 x(Vec3(0.3, -0.1, -9.8));
  const auto identity = [](const S2& y) { return y; };
  const Mat2 J = numeric_jacobian_manifold<2>(identity, x, S2Plus{}, S2Minus{});
  EXPECT_LT(max_abs(J - Mat2::Identity()), 1e-9);
}

}  // namespace
}  // namespace liod::math
