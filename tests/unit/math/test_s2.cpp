#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "liod/math/numeric_diff.hpp"
#include "liod/math/s2.hpp"
#include "unit/math/math_test_utils.hpp"

namespace liod::math {
namespace {

using test::kPi;
using test::max_abs;

constexpr double kGravity_mps2 = 9.81;

/// Orthonormal, tangent and right-handed to tolerance tol.
void expect_valid_basis(const Mat32& B, const Vec3& x, double tol, const std::string& what) {
  const Vec3 x_unit = x.normalized();
  EXPECT_LT(max_abs(B.transpose() * B - Mat2::Identity()), tol) << what;
  EXPECT_LT(max_abs(B.transpose() * x_unit), tol) << what;
  EXPECT_LT((B.col(0).cross(B.col(1)) - x_unit).norm(), tol) << what;
}

S2 make(const Vec3& v, double length, const Vec3& pole = S2::default_pole()) {
  auto x = S2::create(v, length, pole);
  EXPECT_TRUE(x.has_value()) << (x ? std::string() : x.error());
  return x.value_or(S2());
}

/// Random points of length kGravity_mps2, half with the default pole and half with random poles.
std::vector<S2> random_points(std::uint64_t seed, int count) {
  auto rng = test::make_rng(seed);
  std::vector<S2> out;
  for (int i = 0; i < count; ++i) {
    const Vec3 pole = i % 2 == 0 ? S2::default_pole() : test::random_unit(rng);
    out.push_back(make(test::random_unit(rng), kGravity_mps2, pole));
  }
  return out;
}

/// Points at and around the antipode of the pole (the basis singularity), and at the pole.
std::vector<S2> singular_points(std::uint64_t seed) {
  auto rng = test::make_rng(seed);
  std::vector<S2> out;
  for (const Vec3& pole : {S2::default_pole(), Vec3(test::random_unit(rng))}) {
    out.push_back(make(-pole, kGravity_mps2, pole));
    out.push_back(make(pole, kGravity_mps2, pole));
    const Mat32 B_pole = s2_tangent_basis(pole, pole);
    for (const double eps : {1e-300, 1e-150, 1e-12, 1e-8, 1e-4}) {
      const Vec2 dir = test::random_unit(rng).head<2>().normalized();
      out.push_back(make(-pole + eps * (B_pole * dir), kGravity_mps2, pole));
    }
  }
  return out;
}

// ---- construction -----------------------------------------------------------------------------

TEST(S2Create, RejectsBadInputWithMessages) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const auto zero_dir = S2::create(Vec3::Zero(), 1.0);
  ASSERT_FALSE(zero_dir.has_value());
  EXPECT_NE(zero_dir.error().find("direction"), std::string::npos) << zero_dir.error();
  EXPECT_FALSE(S2::create(Vec3(nan, 0.0, 1.0), 1.0).has_value());
  EXPECT_FALSE(S2::create(Vec3(inf, 0.0, 1.0), 1.0).has_value());
  EXPECT_FALSE(S2::create(Vec3(1e308, 1e308, 0.0), 1.0).has_value());  // norm overflows
  for (const double bad_length : {0.0, -9.81, nan, inf}) {
    const auto x = S2::create(Vec3::UnitZ(), bad_length);
    ASSERT_FALSE(x.has_value()) << bad_length;
    EXPECT_NE(x.error().find("length"), std::string::npos) << x.error();
  }
  const auto bad_pole = S2::create(Vec3::UnitZ(), 1.0, Vec3::Zero());
  ASSERT_FALSE(bad_pole.has_value());
  EXPECT_NE(bad_pole.error().find("pole"), std::string::npos) << bad_pole.error();
}

TEST(S2Create, ScalesToTheLength) {
  const S2 g = make(Vec3(0.1, -0.2, -3.0), kGravity_mps2, Vec3(0.0, 0.0, -2.0));
  EXPECT_NEAR(g.vec().norm(), kGravity_mps2, 1e-14);
  EXPECT_DOUBLE_EQ(g.length(), kGravity_mps2);
  EXPECT_LT((g.direction() - Vec3(0.1, -0.2, -3.0).normalized()).norm(), 1e-15);
  EXPECT_LT((g.pole() - Vec3(0.0, 0.0, -1.0)).norm(), 1e-15);
}

TEST(S2Create, VectorConstructorKeepsTheVector) {
  const Vec3 v(0.3, 0.4, -9.0);
  const S2 x(v);
  EXPECT_EQ(x.vec(), v);
  EXPECT_DOUBLE_EQ(x.length(), v.norm());
  const S2 fallback(Vec3::Zero());
  EXPECT_EQ(fallback.vec(), S2::default_pole());
  EXPECT_DOUBLE_EQ(fallback.length(), 1.0);
  const S2 moved = x.with_direction(Vec3::UnitX());
  EXPECT_LT((moved.vec() - v.norm() * Vec3::UnitX()).norm(), 1e-14);
  EXPECT_EQ(x.with_direction(Vec3::Zero()).vec(), v);
}

// ---- tangent basis ----------------------------------------------------------------------------

TEST(S2Basis, OrthonormalTangentRightHanded) {
  for (const S2& x : random_points(1, 2000)) {
    expect_valid_basis(x.tangent_basis(), x.vec(), 2e-15, "random point");
  }
  for (const S2& x : singular_points(2)) {
    expect_valid_basis(x.tangent_basis(), x.vec(), 2e-15, "near the singular direction");
  }
}

TEST(S2Basis, IsThePoleFrameAtThePole) {
  auto rng = test::make_rng(3);
  for (int i = 0; i < 20; ++i) {
    const Vec3 p = test::random_unit(rng);
    const Mat32 B = s2_tangent_basis(p, p);
    // 2e-15 = 9 epsilon: aarch64's fused multiply-adds round the products differently (1.1e-15
    // measured there, below 1e-15 on x86-64).
    expect_valid_basis(B, p, 2e-15, "at the pole");
    // Scaling either argument changes nothing.
    EXPECT_LT(max_abs(s2_tangent_basis(5.0 * p, 0.1 * p) - B), 1e-15);
  }
}

TEST(S2Basis, IsTheMinimalRotationOfThePoleFrame) {
  // B(x) = Rmin(p -> x) B(p), Rmin the rotation about p x x by the angle between p and x.
  auto rng = test::make_rng(4);
  for (int i = 0; i < 200; ++i) {
    const Vec3 p = test::random_unit(rng);
    const Vec3 x = test::random_unit(rng);
    if (x.dot(p) < -0.999) continue;
    const Vec3 axis = p.cross(x);
    const Vec3 phi = std::atan2(axis.norm(), p.dot(x)) * axis.normalized();
    const Mat32 expected = exp_so3(phi) * s2_tangent_basis(p, p);
    EXPECT_LT(max_abs(s2_tangent_basis(x, p) - expected), 1e-13);
  }
}

TEST(S2Basis, IsSmoothAwayFromTheSingularDirection) {
  auto rng = test::make_rng(5);
  const double h = 1e-5;
  int checked = 0;
  for (const S2& x : random_points(6, 1000)) {
    if (x.direction().dot(-x.pole()) > std::cos(0.2)) continue;  // within 0.2 rad of -pole
    const Vec3 t = x.tangent_basis() * Vec2(test::random_unit(rng).head<2>().normalized());
    const Vec3 x0 = x.direction();
    const Mat32 B_plus = s2_tangent_basis(x0 + h * t, x.pole());
    const Mat32 B_minus = s2_tangent_basis(x0 - h * t, x.pole());
    const Mat32 B0 = x.tangent_basis();
    // Lipschitz with a constant of order 1 / (distance to -pole), and no kink: the second
    // difference is O(h^2).
    EXPECT_LT(max_abs(B_plus - B0), 20.0 * h);
    EXPECT_LT(max_abs(B_plus - 2.0 * B0 + B_minus), 400.0 * h * h);
    ++checked;
  }
  EXPECT_GT(checked, 900);
}

TEST(S2Basis, IsContinuousAcrossTheEquatorOfThePole) {
  // The evaluation switches formula between the hemispheres of the pole; it must not show.
  auto rng = test::make_rng(7);
  for (int i = 0; i < 100; ++i) {
    const Vec3 p = test::random_unit(rng);
    const Vec3 e = s2_tangent_basis(p, p) * Vec2(test::random_unit(rng).head<2>().normalized());
    for (const double eps : {1e-15, 1e-12}) {
      const Mat32 B_north = s2_tangent_basis(e + eps * p, p);
      const Mat32 B_south = s2_tangent_basis(e - eps * p, p);
      EXPECT_LT(max_abs(B_north - B_south), 10.0 * eps + 1e-15);
    }
    const double h = 1e-5;
    const Mat32 B_second = s2_tangent_basis(e + h * p, p) - 2.0 * s2_tangent_basis(e, p) +
                           s2_tangent_basis(e - h * p, p);
    EXPECT_LT(max_abs(B_second), 10.0 * h * h);
  }
}

TEST(S2Basis, AtTheSingularDirectionIsTheDocumentedLimit) {
  auto rng = test::make_rng(8);
  for (int i = 0; i < 20; ++i) {
    const Vec3 p = i == 0 ? S2::default_pole() : test::random_unit(rng);
    const Mat32 B_pole = s2_tangent_basis(p, p);
    const Mat32 B_anti = s2_tangent_basis(-p, p);
    expect_valid_basis(B_anti, -p, 2e-15, "at -pole");
    // Documented: B(-p) = [-p1, p2], the limit from the +p1 side.
    EXPECT_LT((B_anti.col(0) + B_pole.col(0)).norm(), 1e-15);
    EXPECT_LT((B_anti.col(1) - B_pole.col(1)).norm(), 1e-15);
    for (const double eps : {1e-12, 1e-9, 1e-6}) {
      // Along +-p1 the limit is B(-p). Rounding of the pole-frame transform (~1e-16) turns the
      // direction of approach by ~1e-16 / eps, and B turns twice as fast.
      const double tol = 10.0 * eps + 1e-15 / eps;
      for (const double side : {1.0, -1.0}) {
        const Mat32 B_near = s2_tangent_basis(-p + side * eps * B_pole.col(0), p);
        EXPECT_LT(max_abs(B_near - B_anti), tol) << eps;
      }
      // Along p2 (a = pi/2) the limit is rotated by pi: [p1, -p2]. No continuous basis exists
      // around -p (hairy-ball theorem).
      const Mat32 B_side = s2_tangent_basis(-p + eps * B_pole.col(1), p);
      EXPECT_LT((B_side.col(0) - B_pole.col(0)).norm(), tol) << eps;
      EXPECT_LT((B_side.col(1) + B_pole.col(1)).norm(), tol) << eps;
    }
  }
}

// ---- boxplus / boxminus -----------------------------------------------------------------------

TEST(S2Boxplus, PreservesTheLengthExactly) {
  auto rng = test::make_rng(9);
  S2 x = make(Vec3(0.0, 0.1, -1.0), kGravity_mps2);
  double worst = 0.0;
  for (int i = 0; i < 10000; ++i) {
    x = boxplus(x, test::random_normal<2>(rng, 1.0));
    worst = std::max(worst, std::abs(x.vec().norm() - kGravity_mps2));
  }
  EXPECT_LT(worst, 4.0 * std::numeric_limits<double>::epsilon() * kGravity_mps2);
  EXPECT_DOUBLE_EQ(x.length(), kGravity_mps2);
}

TEST(S2Boxplus, ZeroIsIdentityAndSelfDifferenceIsZero) {
  auto points = random_points(10, 200);
  const auto singular = singular_points(11);
  points.insert(points.end(), singular.begin(), singular.end());
  for (const S2& x : points) {
    EXPECT_LT((boxplus(x, Vec2::Zero()).vec() - x.vec()).norm(), 1e-14);
    EXPECT_EQ(boxminus(x, x), Vec2::Zero());
  }
}

TEST(S2Boxplus, BoxminusInvertsBoxplus) {
  auto rng = test::make_rng(12);
  auto points = random_points(13, 300);
  const auto singular = singular_points(14);
  points.insert(points.end(), singular.begin(), singular.end());
  for (const S2& x : points) {
    const Vec2 dir = test::random_unit(rng).head<2>().normalized();
    for (const double angle : {1e-12, 1e-8, 1e-3, 0.5, 1.5, 2.5, 3.0, kPi - 1e-6}) {
      const Vec2 u = angle * dir;
      // Near pi the geodesic's direction is fixed by two nearly antipodal vectors: conditioning
      // ~ pi eps / sin(angle).
      const double tol = 1e-14 + 1e-14 / std::sin(std::max(angle, 0.1));
      EXPECT_LT((boxminus(boxplus(x, u), x) - u).norm(), tol) << "angle " << angle;
    }
  }
}

TEST(S2Boxplus, BoxplusInvertsBoxminus) {
  auto rng = test::make_rng(15);
  auto points = random_points(16, 300);
  const auto singular = singular_points(17);
  points.insert(points.end(), singular.begin(), singular.end());
  for (const S2& x : points) {
    std::vector<Vec3> targets = {test::random_unit(rng), -x.direction(),
                                 -x.direction() + 1e-9 * x.tangent_basis().col(1),
                                 x.direction() + 1e-12 * x.tangent_basis().col(0)};
    for (const Vec3& t : targets) {
      const S2 y = make(t, 2.0, test::random_unit(rng));  // another length and pole
      const S2 back = boxplus(x, boxminus(y, x));
      EXPECT_LT((back.direction() - y.direction()).norm(), 1e-14);
      EXPECT_DOUBLE_EQ(back.length(), x.length());
      EXPECT_LE(boxminus(y, x).norm(), kPi + 1e-15);
    }
  }
}

TEST(S2Boxplus, TangentNormIsTheGeodesicAngle) {
  auto rng = test::make_rng(18);
  for (const S2& x : random_points(19, 300)) {
    const Vec2 u = test::uniform(rng, 0.0, kPi) * test::random_unit(rng).head<2>().normalized();
    const Vec3 a = x.direction();
    const Vec3 b = boxplus(x, u).direction();
    EXPECT_NEAR(std::atan2(a.cross(b).norm(), a.dot(b)), u.norm(), 1e-14);
  }
}

// ---- Jacobians against central differences ----------------------------------------------------

std::vector<S2> jacobian_points(std::uint64_t seed) {
  auto points = random_points(seed, 60);
  const auto singular = singular_points(seed + 1);
  points.insert(points.end(), singular.begin(), singular.end());
  return points;
}

std::vector<Vec2> tangent_offsets(std::mt19937_64& rng) {
  const Vec2 dir = test::random_unit(rng).head<2>().normalized();
  return {Vec2::Zero(), 1e-8 * dir, 0.5 * dir, 2.0 * dir, 3.0 * dir};
}

TEST(S2JacobianFd, BoxplusAtZero) {
  for (const S2& x : jacobian_points(20)) {
    const auto f = [&x](const Vec2& u) { return Vec3(boxplus(x, u).vec()); };
    const Mat32 J = numeric_jacobian(f, Vec2::Zero());
    EXPECT_LT(max_abs(J - boxplus_jacobian(x)), 1e-8 * kGravity_mps2);
    EXPECT_LT(max_abs(boxplus_jacobian(x) + hat(x.vec()) * x.tangent_basis()), 1e-15);
    EXPECT_LT(max_abs(boxplus_jacobian(x, Vec2::Zero()) - boxplus_jacobian(x)), 1e-14);
  }
}

TEST(S2JacobianFd, BoxplusAtOffset) {
  auto rng = test::make_rng(21);
  for (const S2& x : jacobian_points(22)) {
    for (const Vec2& u : tangent_offsets(rng)) {
      const auto f = [&x](const Vec2& v) { return Vec3(boxplus(x, v).vec()); };
      const Mat32 J = numeric_jacobian(f, u);
      EXPECT_LT(max_abs(J - boxplus_jacobian(x, u)), 1e-8 * kGravity_mps2) << u.transpose();
    }
  }
}

TEST(S2JacobianFd, BoxminusAmbient) {
  for (const S2& x : jacobian_points(23)) {
    const auto f = [&x](const Vec3& z) { return boxminus(S2(z), x); };
    const Mat23 J = numeric_jacobian(f, x.vec());
    const Mat23 J_analytic = boxminus_jacobian_ambient(x);
    EXPECT_LT(max_abs(J - J_analytic), 1e-8 / kGravity_mps2);
    EXPECT_LT(max_abs(J_analytic * boxplus_jacobian(x) - Mat2::Identity()), 1e-15);
  }
}

TEST(S2JacobianFd, BoxminusFirstArgument) {
  auto rng = test::make_rng(24);
  for (const S2& x : jacobian_points(25)) {
    for (const Vec2& u : tangent_offsets(rng)) {
      // y shares x's pole (a filter state) or has its own pole and length.
      for (const S2& y : {boxplus(x, u), make(boxplus(x, u).vec(), 1.0, test::random_unit(rng))}) {
        const auto f = [&x](const S2& z) { return boxminus(z, x); };
        const Mat2 J = numeric_jacobian_manifold<2>(f, y, S2Plus{}, EuclideanMinus{});
        EXPECT_LT(max_abs(J - boxminus_jacobian(y, x)), 1e-7) << u.transpose();
      }
    }
  }
}

TEST(S2JacobianFd, ResetJacobian) {
  auto rng = test::make_rng(26);
  for (const S2& x : jacobian_points(27)) {
    for (const Vec2& u : tangent_offsets(rng)) {
      const auto f = [&x](const Vec2& v) { return boxplus(x, v); };
      const Mat2 J = numeric_jacobian_manifold<2>(f, u, EuclideanPlus{}, S2Minus{});
      const Mat2 J_reset = reset_jacobian(x, u);
      EXPECT_LT(max_abs(J - J_reset), 1e-8) << u.transpose();
      // The reset and J^kappa are inverses of each other.
      EXPECT_LT(max_abs(boxminus_jacobian(boxplus(x, u), x) * J_reset - Mat2::Identity()), 1e-12)
          << u.transpose();
    }
  }
}

TEST(S2Jacobian, IdentityAtZeroOffset) {
  for (const S2& x : jacobian_points(28)) {
    EXPECT_LT(max_abs(reset_jacobian(x, Vec2::Zero()) - Mat2::Identity()), 1e-15);
    EXPECT_LT(max_abs(boxminus_jacobian(x, x) - Mat2::Identity()), 1e-15);
  }
}

}  // namespace
}  // namespace liod::math
