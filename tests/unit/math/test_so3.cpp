#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "liod/math/numeric_diff.hpp"
#include "liod/math/so3.hpp"
#include "unit/math/math_test_utils.hpp"

namespace liod::math {
namespace {

using test::kPi;
using test::max_abs;
using test::max_abs_diff;

std::string describe(const Vec3& phi) {
  return "phi = (" + std::to_string(phi.x()) + ", " + std::to_string(phi.y()) + ", " +
         std::to_string(phi.z()) + "), |phi| - pi = " + std::to_string(phi.norm() - kPi) +
         ", |phi| = " + std::to_string(phi.norm());
}

/// Every special angle along every test axis.
std::vector<Vec3> special_rotation_vectors() {
  std::vector<Vec3> out;
  for (const double angle : test::special_angles()) {
    for (const Vec3& axis : test::test_axes(7)) out.push_back(angle * axis);
  }
  return out;
}

/// Random rotation vectors with angles uniform in [0, max_angle).
std::vector<Vec3> random_rotation_vectors(std::uint64_t seed, int count, double max_angle) {
  auto rng = test::make_rng(seed);
  std::vector<Vec3> out;
  for (int i = 0; i < count; ++i) {
    out.push_back(test::uniform(rng, 0.0, max_angle) * test::random_unit(rng));
  }
  return out;
}

/// Central-difference step for derivatives of log near |phi| = pi: the perturbation must not carry
/// the angle across pi, where log jumps.
double log_step(const Vec3& phi) {
  return phi.norm() > kPi - 1e-5 ? 1e-7 : kNumericDiffStep;
}

// ---- hat / vee --------------------------------------------------------------------------------

TEST(So3Hat, HatIsCrossProductAndVeeInvertsIt) {
  auto rng = test::make_rng(1);
  for (int i = 0; i < 100; ++i) {
    const Vec3 v = test::random_normal<3>(rng, 2.0);
    const Vec3 w = test::random_normal<3>(rng, 2.0);
    EXPECT_LT((hat(v) * w - v.cross(w)).norm(), 1e-14);
    EXPECT_LT(max_abs(hat(v) + hat(v).transpose()), 1e-300);
    EXPECT_LT((vee(hat(v)) - v).norm(), 1e-15);
  }
}

TEST(So3Hat, VeeUsesTheAntisymmetricPart) {
  const Vec3 v(0.3, -1.2, 2.0);
  Mat3 S;
  S << 1.0, 2.0, 3.0, 2.0, 5.0, 6.0, 3.0, 6.0, 9.0;  // symmetric: contributes nothing
  EXPECT_LT((vee(hat(v) + S) - v).norm(), 1e-15);
}

// ---- exp ----------------------------------------------------------------------------------------

TEST(So3Exp, IsARotation) {
  for (const Vec3& phi : random_rotation_vectors(2, 300, 3.0 * kPi)) {
    const Mat3 R = exp_so3(phi);
    EXPECT_LT(max_abs(R.transpose() * R - Mat3::Identity()), 4e-15) << describe(phi);
    EXPECT_NEAR(R.determinant(), 1.0, 4e-15) << describe(phi);
  }
}

TEST(So3Exp, MatchesLongDoubleReferenceAtSpecialAngles) {
  for (const Vec3& phi : special_rotation_vectors()) {
    EXPECT_LT(max_abs_diff(exp_so3(phi), test::exp_ref(phi)), 1e-15) << describe(phi);
  }
  for (const Vec3& phi : random_rotation_vectors(3, 200, kPi)) {
    EXPECT_LT(max_abs_diff(exp_so3(phi), test::exp_ref(phi)), 1e-15) << describe(phi);
  }
}

TEST(So3Exp, QuaternionAgreesWithMatrix) {
  auto phis = special_rotation_vectors();
  const auto random = random_rotation_vectors(4, 200, 2.0 * kPi);
  phis.insert(phis.end(), random.begin(), random.end());
  for (const Vec3& phi : phis) {
    const Eigen::Quaterniond q = exp_quat(phi);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15) << describe(phi);
    EXPECT_LT(max_abs(q.toRotationMatrix() - exp_so3(phi)), 2e-15) << describe(phi);
  }
}

TEST(So3Exp, SmallAngleIsFirstOrderExact) {
  // For |phi| = 1e-12 the second-order term is 1e-24: R - I must equal [phi]x to relative 1e-12.
  const Vec3 phi = 1e-12 * Vec3(0.6, -0.8, 0.0);
  const Mat3 d = exp_so3(phi) - Mat3::Identity();
  EXPECT_LT(max_abs(d - hat(phi)), 1e-24);
}

// ---- log ----------------------------------------------------------------------------------------

TEST(So3Log, InvertsExpBelowPi) {
  auto phis = random_rotation_vectors(5, 1000, kPi);
  for (const Vec3& phi : special_rotation_vectors()) {
    if (phi.norm() < kPi - 1e-12) phis.push_back(phi);
  }
  for (const Vec3& phi : phis) {
    const Vec3 back = log_so3(exp_so3(phi));
    // Relative accuracy for small angles, absolute 1e-13 elsewhere (near pi the matrix itself only
    // determines the angle to ~1e-15).
    EXPECT_LE((back - phi).norm(), 1e-13 * std::max(phi.norm(), 1e-3) + 1e-300) << describe(phi);
    const Vec3 back_q = log_quat(exp_quat(phi));
    EXPECT_LE((back_q - phi).norm(), 1e-13 * std::max(phi.norm(), 1e-3) + 1e-300) << describe(phi);
  }
}

TEST(So3Log, SmallAnglesKeepRelativeAccuracy) {
  const Vec3 axis = Vec3(1.0, -2.0, 0.5).normalized();
  for (const double angle : {1e-300, 1e-100, 1e-12, 1e-8, 0.5 * kSmallAngle, kSmallAngle,
                             std::nextafter(kSmallAngle, 1.0), 2.0 * kSmallAngle}) {
    const Vec3 phi = angle * axis;
    EXPECT_LE((log_so3(exp_so3(phi)) - phi).norm(), 1e-14 * angle) << describe(phi);
    EXPECT_LE((log_quat(exp_quat(phi)) - phi).norm(), 1e-14 * angle) << describe(phi);
  }
  EXPECT_EQ(log_so3(Mat3::Identity()), Vec3::Zero());
}

TEST(So3Log, NearPiIsAccurate) {
  for (const Vec3& axis : test::test_axes(8)) {
    for (const double angle : {kPi - 1e-4, kPi - 1e-6, kPi - 1e-9, kPi - 1e-12}) {
      const Vec3 phi = angle * axis;
      EXPECT_LT((log_so3(exp_so3(phi)) - phi).norm(), 1e-12) << describe(phi);
    }
  }
}

TEST(So3Log, ExactlyPiArbitraryAxis) {
  for (const Vec3& axis : test::test_axes(9)) {
    // The rotation by pi about n is 2 n n^T - I, exactly symmetric.
    const Mat3 R = 2.0 * axis * axis.transpose() - Mat3::Identity();
    const Vec3 phi = log_so3(R);
    EXPECT_NEAR(phi.norm(), kPi, 1e-14) << axis.transpose();
    EXPECT_LT(phi.normalized().cross(axis).norm(), 1e-14) << axis.transpose();
    EXPECT_LT(max_abs(exp_so3(phi) - R), 1e-14) << axis.transpose();
    // exp at exactly pi from either sign of the axis, then log: the same rotation back.
    for (const double sign : {1.0, -1.0}) {
      const Mat3 R2 = exp_so3(sign * kPi * axis);
      EXPECT_LT(max_abs(exp_so3(log_so3(R2)) - R2), 1e-14) << axis.transpose();
      EXPECT_LE(log_so3(R2).norm(), kPi + 1e-15) << axis.transpose();
    }
  }
}

TEST(So3Log, QuaternionAtPiBothSigns) {
  const Vec3 axis = Vec3(0.0, 0.6, 0.8);
  const Eigen::Quaterniond q(0.0, axis.x(), axis.y(), axis.z());
  const Eigen::Quaterniond q_neg_w(-0.0, axis.x(), axis.y(), axis.z());
  for (const auto& quat : {q, q_neg_w}) {
    const Vec3 phi = log_quat(quat);
    EXPECT_NEAR(phi.norm(), kPi, 1e-15);
    EXPECT_LT(phi.normalized().cross(axis).norm(), 1e-15);
  }
}

TEST(So3Log, WrapsAnglesAbovePi) {
  for (const Vec3& phi : random_rotation_vectors(10, 200, 2.0 * kPi)) {
    if (phi.norm() <= kPi + 1e-6 || phi.norm() >= 2.0 * kPi - 1e-6) continue;
    const Vec3 expected = phi - 2.0 * kPi * phi.normalized();
    EXPECT_LT((log_so3(exp_so3(phi)) - expected).norm(), 1e-13) << describe(phi);
  }
}

TEST(So3Log, ExpOfLogIsIdentityOnRandomRotations) {
  auto rng = test::make_rng(11);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Quaterniond q(Eigen::Vector4d(test::random_normal<4>(rng, 1.0)).normalized());
    const Mat3 R = q.toRotationMatrix();
    EXPECT_LT(max_abs(exp_so3(log_so3(R)) - R), 2e-15);
    EXPECT_LT((log_quat(q) - log_quat(Eigen::Quaterniond(-q.coeffs()))).norm(), 1e-15);
  }
}

// ---- Jacobians: closed forms ------------------------------------------------------------------

TEST(So3Jacobian, RightJacobianMatchesLongDoubleReference) {
  auto phis = special_rotation_vectors();
  const auto random = random_rotation_vectors(12, 200, kPi);
  phis.insert(phis.end(), random.begin(), random.end());
  for (const Vec3& phi : phis) {
    EXPECT_LT(max_abs_diff(right_jacobian(phi), test::right_jacobian_ref(phi)), 1e-15)
        << describe(phi);
    EXPECT_LT(max_abs_diff(left_jacobian(phi), test::right_jacobian_ref(-phi)), 1e-15)
        << describe(phi);
    EXPECT_LT(max_abs_diff(right_jacobian_inv(phi), test::right_jacobian_inv_ref(phi)), 1e-15)
        << describe(phi);
    EXPECT_LT(max_abs_diff(left_jacobian_inv(phi), test::right_jacobian_inv_ref(-phi)), 1e-15)
        << describe(phi);
  }
}

TEST(So3Jacobian, InversesAreInverses) {
  auto phis = special_rotation_vectors();
  const auto random = random_rotation_vectors(13, 300, 1.9 * kPi);
  phis.insert(phis.end(), random.begin(), random.end());
  for (const Vec3& phi : phis) {
    EXPECT_LT(max_abs(right_jacobian(phi) * right_jacobian_inv(phi) - Mat3::Identity()), 1e-13)
        << describe(phi);
    EXPECT_LT(max_abs(left_jacobian_inv(phi) * left_jacobian(phi) - Mat3::Identity()), 1e-13)
        << describe(phi);
  }
}

TEST(So3Jacobian, LeftIsRotatedRight) {
  for (const Vec3& phi : special_rotation_vectors()) {
    EXPECT_LT(max_abs(left_jacobian(phi) - exp_so3(phi) * right_jacobian(phi)), 1e-15)
        << describe(phi);
  }
}

// ---- Jacobians against central differences ----------------------------------------------------

/// All special rotation vectors plus random ones with angles in [0, pi].
std::vector<Vec3> jacobian_test_points(std::uint64_t seed) {
  auto phis = special_rotation_vectors();
  const auto random = random_rotation_vectors(seed, 50, kPi);
  phis.insert(phis.end(), random.begin(), random.end());
  return phis;
}

TEST(So3JacobianFd, RightJacobianIsFirstOrderExpansion) {
  // exp(phi + d) = exp(phi) exp(Jr d): Jr = d(exp(phi + d) boxminus exp(phi))/dd.
  for (const Vec3& phi : jacobian_test_points(14)) {
    const auto f = [](const Vec3& p) { return exp_so3(p); };
    const Mat3 J = numeric_jacobian_manifold<3>(f, phi, EuclideanPlus{}, So3Minus{});
    EXPECT_LT(max_abs(J - right_jacobian(phi)), 1e-8) << describe(phi);
  }
}

TEST(So3JacobianFd, LeftJacobianIsFirstOrderExpansion) {
  // exp(phi + d) = exp(Jl d) exp(phi): Jl = d log(exp(phi + d) exp(phi)^T)/dd.
  const auto left_minus = [](const Mat3& A, const Mat3& B) { return log_so3(A * B.transpose()); };
  for (const Vec3& phi : jacobian_test_points(15)) {
    const auto f = [](const Vec3& p) { return exp_so3(p); };
    const Mat3 J = numeric_jacobian_manifold<3>(f, phi, EuclideanPlus{}, left_minus);
    EXPECT_LT(max_abs(J - left_jacobian(phi)), 1e-8) << describe(phi);
  }
}

TEST(So3JacobianFd, RightJacobianInverseIsLogDerivative) {
  // log(exp(phi) exp(d)) = phi + Jr^-1 d, valid while the angle stays below pi.
  for (const Vec3& phi : jacobian_test_points(16)) {
    if (phi.norm() > kPi - 1e-6 + 1e-12) continue;
    const Mat3 R = exp_so3(phi);
    const auto f = [&R](const Vec3& d) { return log_so3(R * exp_so3(d)); };
    const Mat3 J = numeric_jacobian(f, Vec3::Zero(), log_step(phi));
    EXPECT_LT(max_abs(J - right_jacobian_inv(phi)), 1e-7) << describe(phi);
  }
}

TEST(So3JacobianFd, LeftJacobianInverseIsLogDerivative) {
  for (const Vec3& phi : jacobian_test_points(17)) {
    if (phi.norm() > kPi - 1e-6 + 1e-12) continue;
    const Mat3 R = exp_so3(phi);
    const auto f = [&R](const Vec3& d) { return log_so3(exp_so3(d) * R); };
    const Mat3 J = numeric_jacobian(f, Vec3::Zero(), log_step(phi));
    EXPECT_LT(max_abs(J - left_jacobian_inv(phi)), 1e-7) << describe(phi);
  }
}

TEST(So3JacobianFd, ExpActionJacobian) {
  auto rng = test::make_rng(18);
  for (const Vec3& phi : jacobian_test_points(19)) {
    const Vec3 v = test::random_normal<3>(rng, 3.0);
    const auto f = [&v](const Vec3& p) { return Vec3(exp_so3(p) * v); };
    const Mat3 J = numeric_jacobian(f, phi);
    EXPECT_LT(max_abs(J - exp_action_jacobian(phi, v)), 1e-8 * (1.0 + v.norm())) << describe(phi);
  }
}

TEST(So3JacobianFd, RotationActionJacobians) {
  auto rng = test::make_rng(20);
  for (const Vec3& phi : jacobian_test_points(21)) {
    const Mat3 R = exp_so3(phi);
    const Vec3 v = test::random_normal<3>(rng, 3.0);
    const auto rotate = [&v](const Mat3& A) { return Vec3(A * v); };
    const auto rotate_back = [&v](const Mat3& A) { return Vec3(A.transpose() * v); };
    const Mat3 J = numeric_jacobian_manifold<3>(rotate, R, So3Plus{}, EuclideanMinus{});
    const Mat3 J_inv = numeric_jacobian_manifold<3>(rotate_back, R, So3Plus{}, EuclideanMinus{});
    EXPECT_LT(max_abs(J - rotation_action_jacobian(R, v)), 1e-8 * (1.0 + v.norm()))
        << describe(phi);
    EXPECT_LT(max_abs(J_inv - inverse_rotation_action_jacobian(R, v)), 1e-8 * (1.0 + v.norm()))
        << describe(phi);
  }
}

TEST(So3JacobianFd, BoxplusJacobians) {
  auto rng = test::make_rng(22);
  for (const Vec3& phi : jacobian_test_points(23)) {
    const Mat3 R = exp_so3(test::uniform(rng, 0.0, kPi) * test::random_unit(rng));
    const BoxplusJacobians J = boxplus_jacobians(R, phi);
    const auto f_R = [&phi](const Mat3& A) { return boxplus(A, phi); };
    const auto f_phi = [&R](const Vec3& p) { return boxplus(R, p); };
    const Mat3 J_R = numeric_jacobian_manifold<3>(f_R, R, So3Plus{}, So3Minus{});
    const Mat3 J_phi = numeric_jacobian_manifold<3>(f_phi, phi, EuclideanPlus{}, So3Minus{});
    EXPECT_LT(max_abs(J_R - J.J_out_R), 1e-8) << describe(phi);
    EXPECT_LT(max_abs(J_phi - J.J_out_phi), 1e-8) << describe(phi);
  }
}

TEST(So3JacobianFd, BoxminusJacobians) {
  auto rng = test::make_rng(24);
  for (const Vec3& r : jacobian_test_points(25)) {
    if (r.norm() > kPi - 1e-6 + 1e-12) continue;
    const Mat3 R2 = exp_so3(test::uniform(rng, 0.0, kPi) * test::random_unit(rng));
    const Mat3 R1 = boxplus(R2, r);
    const BoxminusJacobians J = boxminus_jacobians(R1, R2);
    const double h = log_step(r);
    const auto f_1 = [&R2](const Mat3& A) { return boxminus(A, R2); };
    const auto f_2 = [&R1](const Mat3& B) { return boxminus(R1, B); };
    const Mat3 J_1 = numeric_jacobian_manifold<3>(f_1, R1, So3Plus{}, EuclideanMinus{}, h);
    const Mat3 J_2 = numeric_jacobian_manifold<3>(f_2, R2, So3Plus{}, EuclideanMinus{}, h);
    EXPECT_LT(max_abs(J_1 - J.J_diff_R1), 1e-7) << describe(r);
    EXPECT_LT(max_abs(J_2 - J.J_diff_R2), 1e-7) << describe(r);
  }
}

// ---- boxplus / boxminus -----------------------------------------------------------------------

TEST(So3Boxplus, BoxminusInvertsBoxplus) {
  auto rng = test::make_rng(26);
  for (const Vec3& phi : jacobian_test_points(27)) {
    const Mat3 R = exp_so3(test::uniform(rng, 0.0, 2.0 * kPi) * test::random_unit(rng));
    if (phi.norm() < kPi - 1e-9) {
      EXPECT_LT((boxminus(boxplus(R, phi), R) - phi).norm(), 1e-12 * std::max(phi.norm(), 1e-3))
          << describe(phi);
    }
    const Mat3 R1 = exp_so3(test::uniform(rng, 0.0, 2.0 * kPi) * test::random_unit(rng));
    EXPECT_LT(max_abs(boxplus(R, boxminus(R1, R)) - R1), 1e-14);
  }
}

// ---- orthonormalize ---------------------------------------------------------------------------

TEST(So3Orthonormalize, ProjectsOntoTheNearestRotation) {
  auto rng = test::make_rng(28);
  for (int i = 0; i < 100; ++i) {
    const Mat3 R = exp_so3(test::uniform(rng, 0.0, kPi) * test::random_unit(rng));
    Mat3 noise;
    for (int c = 0; c < 3; ++c) noise.col(c) = test::random_normal<3>(rng, 1e-3);
    const Mat3 M = R + noise;
    const Mat3 Q = orthonormalize(M);
    EXPECT_LT(max_abs(Q.transpose() * Q - Mat3::Identity()), 1e-14);
    EXPECT_NEAR(Q.determinant(), 1.0, 1e-14);
    // Local optimality: no nearby rotation is closer to M in Frobenius norm.
    const double best = (M - Q).norm();
    for (int k = 0; k < 10; ++k) {
      const Mat3 other = boxplus(Q, test::random_normal<3>(rng, 1e-4));
      EXPECT_GE((M - other).norm(), best - 1e-15);
    }
    EXPECT_LT(max_abs(orthonormalize(R) - R), 1e-14);
  }
}

TEST(So3Orthonormalize, ReflectionGivesARotation) {
  const Mat3 Q = orthonormalize(-Mat3::Identity());
  EXPECT_LT(max_abs(Q.transpose() * Q - Mat3::Identity()), 1e-14);
  EXPECT_NEAR(Q.determinant(), 1.0, 1e-14);
}

}  // namespace
}  // namespace liod::math
