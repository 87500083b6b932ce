#pragma once
/// @file numeric_diff.hpp
/// Central finite-difference Jacobians, for checking analytic Jacobians in tests (the math
/// library's and the filter's). Header-only, templates on functors; pure and thread-safe when the
/// functors are.
///
/// Vector spaces:  J(:, i) = (f(x + h e_i) - f(x - h e_i)) / (2h).
/// Manifolds:      J(:, i) = ((f(x [+] h e_i) [-] f(x)) - (f(x [+] -h e_i) [-] f(x))) / (2h),
/// i.e. the Jacobian of d -> f(x [+] d) [-] f(x) at d = 0, with [+] the input manifold's boxplus
/// and
/// [-] the output manifold's boxminus (Sola et al., arXiv 1812.01537, Sec. III-B). The truncation
/// error is O(h^2) and the rounding error O(eps / h); the default step balances them for functions
/// of unit scale (about 1e-10 absolute error).

#include <Eigen/Core>
#include <type_traits>

#include "liod/math/s2.hpp"
#include "liod/math/so3.hpp"

namespace liod::math {

/// Default central-difference step (in the units of the input or of its tangent space).
inline constexpr double kNumericDiffStep = 1e-6;

/// Jacobian (m x n) of f: R^n -> R^m at x. f takes a column vector of x's type and returns an Eigen
/// column vector (fixed or dynamic size).
template <typename F, typename Derived>
auto numeric_jacobian(const F& f, const Eigen::MatrixBase<Derived>& x,
                      double step = kNumericDiffStep) {
  using In = typename Derived::PlainObject;
  using Out = typename std::decay_t<std::invoke_result_t<const F&, const In&>>::PlainObject;
  using Jacobian = Eigen::Matrix<double, Out::RowsAtCompileTime, In::RowsAtCompileTime>;
  const In x0 = x;
  const Out f0 = f(x0);
  Jacobian J(f0.size(), x0.size());
  for (Eigen::Index i = 0; i < x0.size(); ++i) {
    In x_plus = x0;
    In x_minus = x0;
    x_plus(i) += step;
    x_minus(i) -= step;
    const Out f_plus = f(x_plus);
    const Out f_minus = f(x_minus);
    J.col(i) = (f_plus - f_minus) / (x_plus(i) - x_minus(i));  // the step actually taken
  }
  return J;
}

/// Jacobian of d -> f(plus_in(x, d)) [-] f(x) at d = 0, kInDim the input tangent dimension.
/// plus_in(x, d) takes an Eigen::Matrix<double, kInDim, 1>; minus_out(a, b) = a [-] b returns an
/// Eigen column vector whose size is the output tangent dimension.
template <int kInDim, typename F, typename X, typename PlusIn, typename MinusOut>
auto numeric_jacobian_manifold(const F& f, const X& x, const PlusIn& plus_in,
                               const MinusOut& minus_out, double step = kNumericDiffStep) {
  static_assert(kInDim > 0, "numeric_jacobian_manifold needs a fixed input tangent dimension");
  using Tangent = Eigen::Matrix<double, kInDim, 1>;
  const auto y0 = f(x);
  using Out = typename std::decay_t<decltype(minus_out(y0, y0))>::PlainObject;
  using Jacobian = Eigen::Matrix<double, Out::RowsAtCompileTime, kInDim>;
  const Out zero = minus_out(y0, y0);
  Jacobian J(zero.size(), kInDim);
  for (int i = 0; i < kInDim; ++i) {
    const Tangent d = step * Tangent::Unit(i);
    const Out e_plus = minus_out(f(plus_in(x, d)), y0);
    const Out e_minus = minus_out(f(plus_in(x, Tangent(-d))), y0);
    J.col(i) = (e_plus - e_minus) / (2.0 * step);
  }
  return J;
}

/// Ready-made boxplus/boxminus functors for numeric_jacobian_manifold.
struct EuclideanPlus {
  template <typename A, typename B>
  auto operator()(const A& x, const B& d) const {
    return (x + d).eval();
  }
};
struct EuclideanMinus {
  template <typename A, typename B>
  auto operator()(const A& a, const B& b) const {
    return (a - b).eval();
  }
};
struct So3Plus {
  Mat3 operator()(const Mat3& R, const Vec3& d) const { return boxplus(R, d); }
};
struct So3Minus {
  Vec3 operator()(const Mat3& R1, const Mat3& R2) const { return boxminus(R1, R2); }
};
struct S2Plus {
  S2 operator()(const S2& x, const Vec2& d) const { return boxplus(x, d); }
};
struct S2Minus {
  Vec2 operator()(const S2& y, const S2& x) const { return boxminus(y, x); }
};

}  // namespace liod::math
