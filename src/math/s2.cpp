#include "liod/math/s2.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace liod::math {
namespace {

/// Below this value of wx^2 + wy^2 (|(wx, wy)| < ~3e-16, the rounding level of the pole-frame
/// transform P^T x) the direction is taken to be exactly -e_z and the documented fallback is used,
/// so that x = -p gives the same basis for every pole.
constexpr double kMinPlanarNorm2 = 1e-31;

/// True when v can be normalised: finite with a finite, non-zero norm.
bool normalisable(const Vec3& v) {
  const double n = v.norm();
  return v.allFinite() && std::isfinite(n) && n > 0.0;
}

/// C(w) = Rmin(e_z -> w) [e_x e_y] for a unit w (see s2.hpp for the formula and the handling of
/// w = -e_z).
Mat32 basis_from_ez(const Vec3& w) {
  const double wx = w.x();
  const double wy = w.y();
  const double wz = w.z();
  const double planar2 = wx * wx + wy * wy;
  Mat32 B;
  if (wz < 0.0 && planar2 <= kMinPlanarNorm2) {
    // The antipode of e_z: the limit approached from the +x side.
    B << -1.0, 0.0, 0.0, 1.0, 0.0, 0.0;
    return B;
  }
  // k = 1 / (1 + wz); on the southern hemisphere the equal form (1 - wz) / (1 - wz^2) avoids the
  // cancellation in 1 + wz.
  const double k = wz >= 0.0 ? 1.0 / (1.0 + wz) : (1.0 - wz) / planar2;
  B << 1.0 - k * wx * wx, -k * wx * wy, -k * wx * wy, 1.0 - k * wy * wy, -wx, -wy;
  return B;
}

/// The pole frame P = [p1 p2 p] of a unit pole p.
Mat3 pole_frame(const Vec3& pole_unit) {
  Mat3 P;
  P.leftCols<2>() = basis_from_ez(pole_unit);
  P.col(2) = pole_unit;
  return P;
}

std::string format_vec(const Vec3& v) {
  std::ostringstream os;
  os.precision(17);
  os << '(' << v.x() << ", " << v.y() << ", " << v.z() << ')';
  return os.str();
}

/// d(x^ boxplus (u + d))/d(d) at d = 0 for the unit direction x^ (3x2).
Mat32 unit_boxplus_jacobian(const Vec3& x_unit, const Mat32& B_x, const Vec2& u) {
  return exp_action_jacobian(B_x * u, x_unit) * B_x;
}

/// d(z boxminus y)/d(z) at z = y for unit z, y (2x3): B(y)^T [y^]x.
Mat23 unit_boxminus_jacobian(const Vec3& y_unit, const Mat32& B_y) {
  return B_y.transpose() * hat(y_unit);
}

}  // namespace

Mat32 s2_tangent_basis(const Vec3& direction, const Vec3& pole) {
  const Vec3 p = normalisable(pole) ? Vec3(pole.normalized()) : S2::default_pole();
  const Vec3 x = normalisable(direction) ? Vec3(direction.normalized()) : p;
  const Mat3 P = pole_frame(p);
  return P * basis_from_ez(P.transpose() * x);
}

S2::S2() : S2(default_pole(), 1.0, default_pole()) {}

S2::S2(const Vec3& v) : S2(default_pole(), 1.0, default_pole()) {
  if (normalisable(v)) {
    length_ = v.norm();
    vec_ = v;
  }
}

S2::S2(const Vec3& direction_unit, double length_in, const Vec3& pole_unit)
    : vec_(length_in * direction_unit), length_(length_in), pole_(pole_unit) {}

std::expected<S2, std::string> S2::create(const Vec3& v, double length, const Vec3& pole) {
  if (!normalisable(v)) {
    return std::unexpected("S2::create: direction " + format_vec(v) + " is zero or not finite");
  }
  if (!std::isfinite(length) || length <= 0.0) {
    std::ostringstream os;
    os.precision(17);
    os << "S2::create: length " << length << " must be finite and > 0";
    return std::unexpected(os.str());
  }
  if (!normalisable(pole)) {
    return std::unexpected("S2::create: pole " + format_vec(pole) + " is zero or not finite");
  }
  return S2(v.normalized(), length, pole.normalized());
}

S2 S2::with_direction(const Vec3& v) const {
  if (!normalisable(v)) return *this;
  return S2(v.normalized(), length_, pole_);
}

S2 boxplus(const S2& x, const Vec2& u) {
  // Rotating and re-normalising keeps |result| == |x| to rounding after any number of steps.
  return x.with_direction(exp_so3(x.tangent_basis() * u) * x.vec());
}

Vec2 boxminus(const S2& y, const S2& x) {
  const Vec3 a = x.direction();
  const Vec3 b = y.direction();
  // The same direction is exactly zero: a x a is not exactly zero where the compiler fuses
  // multiply-adds (aarch64: fma(a1, a2, -a2 a1) is the rounding error of a2 a1).
  if (a == b) return Vec2::Zero();
  const Vec3 c = a.cross(b);
  const double s = c.norm();  // sin(theta)
  const double cos_theta = a.dot(b);
  if (s == 0.0) {
    // Same point, or exact antipode: any geodesic of length pi; take the first basis direction.
    return cos_theta >= 0.0 ? Vec2::Zero() : Vec2(std::numbers::pi, 0.0);
  }
  const double theta = std::atan2(s, cos_theta);
  // Project before normalising: when y is within rounding of -x, c is pure rounding noise and need
  // not be perpendicular to x; its tangent part still gives a valid geodesic direction, and the
  // result keeps |u| = theta, so x boxplus u lands on y.
  const Vec2 c_tangent = x.tangent_basis().transpose() * c;
  const double c_tangent_norm = c_tangent.norm();
  if (c_tangent_norm == 0.0) return Vec2(theta, 0.0);
  return (theta / c_tangent_norm) * c_tangent;
}

Mat32 boxplus_jacobian(const S2& x) {
  return -hat(x.vec()) * x.tangent_basis();
}

Mat32 boxplus_jacobian(const S2& x, const Vec2& u) {
  const Mat32 B = x.tangent_basis();
  return exp_action_jacobian(B * u, x.vec()) * B;
}

Mat23 boxminus_jacobian_ambient(const S2& x) {
  return x.tangent_basis().transpose() * hat(x.vec()) / (x.length() * x.length());
}

Mat2 boxminus_jacobian(const S2& y, const S2& x) {
  // With e = (y boxplus d) boxminus x: x^ boxplus e = y^ boxplus d. Differentiating both sides,
  // M de = -[y^]x B(y) dd with M = d(x^ boxplus (e0 + de))/d(de); the left inverse B(y)^T [y^]x of
  // -[y^]x B(y) gives de = (B(y)^T [y^]x M)^-1 dd.
  const Vec3 x_unit = x.direction();
  const Mat32 B_x = x.tangent_basis();
  const Mat2 A = unit_boxminus_jacobian(y.direction(), y.tangent_basis()) *
                 unit_boxplus_jacobian(x_unit, B_x, boxminus(y, x));
  return A.inverse();
}

Mat2 reset_jacobian(const S2& x, const Vec2& u) {
  const S2 y = boxplus(x, u);
  return unit_boxminus_jacobian(y.direction(), y.tangent_basis()) *
         unit_boxplus_jacobian(x.direction(), x.tangent_basis(), u);
}

}  // namespace liod::math
