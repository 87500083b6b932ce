#include <gtest/gtest.h>

#include <random>

#include "liod/math/numeric_diff.hpp"
#include "liod/types/nav_state.hpp"

namespace liod {
namespace {

using math::Vec3;

Vec24 random_vec24(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  Vec24 v;
  for (int i = 0; i < ErrIdx::kDim; ++i) v(i) = n(rng);
  return v;
}

NavState random_state(std::mt19937_64& rng) {
  NavState x;
  x.stamp_ns = 123456789;
  x.gravity = math::S2::create(Vec3(0.0, 0.0, -9.81), 9.81).value();
  return boxplus(x, random_vec24(rng, 0.8));
}

TEST(NavState, BoxplusBoxminusRoundTrip) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const NavState x = random_state(rng);
    const Vec24 dx = random_vec24(rng, 0.5);
    const NavState y = boxplus(x, dx);
    EXPECT_LT((boxminus(y, x) - dx).norm(), 1e-9) << trial;
    EXPECT_EQ(y.stamp_ns, x.stamp_ns);
    const NavState z = random_state(rng);
    const NavState back = boxplus(z, boxminus(x, z));
    EXPECT_LT(boxminus(back, x).norm(), 1e-9) << trial;
    EXPECT_LT((back.R_world_imu - x.R_world_imu).norm(), 1e-9);
    EXPECT_LT((back.gravity.vec() - x.gravity.vec()).norm(), 1e-8);
  }
}

TEST(NavState, BoxminusJacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    const NavState x0 = random_state(rng);
    const NavState x = boxplus(x0, random_vec24(rng, 0.4));
    const auto identity = [](const NavState& s) { return s; };
    const auto plus = [](const NavState& s, const Vec24& d) { return boxplus(s, d); };
    const auto minus = [&](const NavState& a, const NavState& b) {
      return Vec24(boxminus(a, x0) - boxminus(b, x0));
    };
    const Mat24 J_num = math::numeric_jacobian_manifold<ErrIdx::kDim>(identity, x, plus, minus);
    const Mat24 J = boxminus_jacobian(x, x0);
    EXPECT_LT((J - J_num).cwiseAbs().maxCoeff(), 1e-7) << trial;
    // Not the identity: the test would catch a missing rotation/S2 block.
    EXPECT_GT((J - Mat24::Identity()).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(NavState, ResetJacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const NavState x = random_state(rng);
    const Vec24 dx = random_vec24(rng, 0.3);
    const auto f = [&](const Vec24& u) { return boxplus(x, u); };
    const auto minus = [](const NavState& a, const NavState& b) { return boxminus(a, b); };
    const Mat24 J_num =
        math::numeric_jacobian_manifold<ErrIdx::kDim>(f, dx, math::EuclideanPlus{}, minus);
    EXPECT_LT((reset_jacobian(x, dx) - J_num).cwiseAbs().maxCoeff(), 1e-7) << trial;
  }
  // Identity at dx = 0.
  const NavState x = random_state(rng);
  EXPECT_LT((reset_jacobian(x, Vec24::Zero()) - Mat24::Identity()).norm(), 1e-12);
}

}  // namespace
}  // namespace liod
