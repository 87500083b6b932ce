#pragma once
/// @file s2.hpp
/// The 2-sphere S2 of 3-vectors with a fixed length (the gravity vector of the filter state), with
/// the boxplus/boxminus of IKFoM (He, Xu, Zhang, arXiv 2102.03804, its S2 manifold)
/// and the Jacobians an error-state Kalman filter needs.
///
/// Operations (x, y on the sphere, x^ = x / |x|, B(x) the 3x2 tangent basis below):
///   x boxplus u  = exp(B(x) u) x,                              u in R^2 [rad]
///   y boxminus x = B(x)^T theta n,  theta = atan2(|x^ x y^|, x^.y^),  n = (x^ x y^) / |x^ x y^|,
/// so x boxplus (y boxminus x) = y for every y and (x boxplus u) boxminus x = u for |u| < pi: the
/// chart is the exponential map of the sphere at x, |u| is the geodesic angle [rad].
///
/// Tangent basis B(x). Every S2 carries a unit "pole" p (default -e_z: gravity in a z-up frame) and
/// the fixed pole frame P = [p1 p2 p] (a rotation; [p1 p2] = C(p) with C defined below). B(x) is
/// the pole frame's tangent pair (p1, p2) carried to x^ by the minimal rotation that takes p onto
/// x^:
///   B(x) = Rmin(p -> x^) [p1 p2] = P C(P^T x^),
///   C(w) = [[1 - k wx^2, -k wx wy], [-k wx wy, 1 - k wy^2], [-wx, -wy]],  k = 1 / (1 + wz),
/// (C(w) = Rmin(e_z -> w) [e_x e_y]). B is orthonormal, tangent (B^T x = 0) and right-handed
/// (b1 x b2 = x^), and it is an analytic function of x everywhere except at x^ = -p, where no
/// continuous choice exists (hairy-ball theorem). Singularity handling: for wz < 0 the factor is
/// evaluated as k = (1 - wz) / (wx^2 + wy^2), which equals 1/(1 + wz) on the unit sphere but has no
/// cancellation, so B stays orthonormal to rounding up to the antipode of the pole. Approaching -p
/// along the tangent direction cos(a) p1 + sin(a) p2, B tends to [-p1, p2] rotated by 2a about -p;
/// at x^ = -p (to within ~3e-16, the rounding of P^T x^) B is the a = 0 limit, B(-p) = [-p1, p2].
/// Near -p the basis is well defined but changes fast (like 2 / distance). Choose the pole near the
/// expected value of x (e.g. the initial gravity direction) so that x never comes near -p; the
/// boxplus/boxminus round trips and the Jacobians below hold everywhere, -p included.
///
/// Jacobian naming: J_out_in is d(out)/d(in); an S2 argument x is perturbed as x boxplus d and the
/// Jacobian is taken with respect to d at d = 0. All functions are pure; S2 is a value type with no
/// shared state (thread-safe to use from several threads on distinct or const objects).

#include <Eigen/Core>
#include <expected>
#include <string>

#include "liod/math/so3.hpp"

namespace liod::math {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat23 = Eigen::Matrix<double, 2, 3>;

/// The deterministic tangent basis B of the unit direction `direction` for pole `pole` (both need
/// not be normalised; zero or non-finite inputs give the basis of the default pole at the pole).
/// This is the construction documented at the top of this file.
Mat32 s2_tangent_basis(const Vec3& direction, const Vec3& pole);

/// A 3-vector of fixed length (units of the vector, e.g. m/s^2 for gravity) on the 2-sphere.
class S2 {
 public:
  /// Tangent-space dimension.
  static constexpr int kDim = 2;

  /// The default pole -e_z (the basis is best conditioned around it, singular at +e_z).
  static Vec3 default_pole() { return {0.0, 0.0, -1.0}; }

  /// Unit vector along the default pole.
  S2();
  /// The vector v itself (length |v|) with the default pole. If v is zero or not finite, the S2 is
  /// the unit vector along the pole (use create() to get an error instead).
  explicit S2(const Vec3& v);
  /// Direction of v scaled to `length`, basis pole `pole`. Errors name the offending value: zero or
  /// non-finite v, non-positive or non-finite length, zero or non-finite pole.
  static std::expected<S2, std::string> create(const Vec3& v, double length,
                                               const Vec3& pole = default_pole());

  /// The vector, |vec()| == length() to rounding.
  const Vec3& vec() const { return vec_; }
  /// The fixed length.
  double length() const { return length_; }
  /// vec() / length().
  Vec3 direction() const { return vec_ / length_; }
  /// The unit pole of the tangent basis.
  const Vec3& pole() const { return pole_; }
  /// B(x): 3x2 orthonormal basis of the tangent plane at this point (see the file comment).
  Mat32 tangent_basis() const { return s2_tangent_basis(vec_, pole_); }

  /// A copy pointing along v, with this point's length and pole. If v is zero or not finite, an
  /// unchanged copy.
  S2 with_direction(const Vec3& v) const;

 private:
  /// Unchecked: direction_unit has norm 1, length_in > 0, pole_unit has norm 1.
  S2(const Vec3& direction_unit, double length_in, const Vec3& pole_unit);

  Vec3 vec_;
  double length_;
  Vec3 pole_;
};

/// x boxplus u = exp(B(x) u) x (length and pole of x kept, the length restored exactly).
S2 boxplus(const S2& x, const Vec2& u);
/// y boxminus x in R^2 [rad]: the tangent coordinates at x of the geodesic from x to y; lengths
/// are ignored. For y = -x (within rounding; no unique geodesic) the result has norm pi and a
/// deterministic direction, (pi, 0) when x^ x y^ is exactly zero.
Vec2 boxminus(const S2& y, const S2& x);

/// J_out_u = d(x boxplus u)/d(u) at u = 0: -[x]x B(x) (3x2, units of x per rad).
Mat32 boxplus_jacobian(const S2& x);
/// J_out_u = d(x boxplus (u + d))/d(d) at d = 0: -exp(B u) [x]x Jr(B u) B(x) (3x2).
Mat32 boxplus_jacobian(const S2& x, const Vec2& u);
/// J_diff_z = d(z boxminus x)/d(z) at z = x, for z a free 3-vector (its direction is what counts):
/// B(x)^T [x]x / |x|^2 (2x3). It is a left inverse of boxplus_jacobian(x).
Mat23 boxminus_jacobian_ambient(const S2& x);
/// J_diff_y = d((y boxplus d) boxminus x)/d(d) at d = 0 (2x2): the S2 block of the Jacobian J^kappa
/// of FAST-LIO2's iterated update (arXiv 2107.06829). Equals reset_jacobian(x, y boxminus x)^-1
/// when y and x share the pole. Singular as y approaches -x.
Mat2 boxminus_jacobian(const S2& y, const S2& x);
/// J_new_old = d((x boxplus (u + d)) boxminus (x boxplus u))/d(d) at d = 0 (2x2): maps an error
/// expressed at x (shifted by the correction u) to the tangent space at x boxplus u; the covariance
/// reset after an update is P <- J P J^T (IKFoM, arXiv 2102.03804, the covariance reset of its
/// error-state iterated Kalman filter). Identity at u = 0.
Mat2 reset_jacobian(const S2& x, const Vec2& u);

}  // namespace liod::math
