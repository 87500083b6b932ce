#pragma once
/// @file so3.hpp
/// The rotation group SO(3) on Eigen: hat/vee, exp/log, the right and left Jacobians and their
/// inverses, and the right-perturbation boxplus/boxminus used by the error-state filter.
///
/// Conventions (as in Sola et al., "A micro Lie theory", arXiv 1812.01537):
///   exp(phi) = I + sin|phi|/|phi| [phi]x + (1 - cos|phi|)/|phi|^2 [phi]x^2,
///   R boxplus phi = R exp(phi)   (right, body-frame perturbation),
///   exp(phi + dphi) ~= exp(phi) exp(Jr(phi) dphi),  exp(phi + dphi) ~= exp(Jl(phi) dphi) exp(phi).
/// Every function is pure and thread-safe. Small angles use Taylor series below kSmallAngle.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace liod::math {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Below this rotation angle [rad] the closed forms switch to their Taylor series.
inline constexpr double kSmallAngle = 1e-5;

/// Skew-symmetric matrix [v]x with [v]x w = v x w.
Mat3 hat(const Vec3& v);
/// Inverse of hat for a skew-symmetric matrix (the antisymmetric part of M is used).
Vec3 vee(const Mat3& M);

/// Exponential map R^3 -> SO(3) (Rodrigues).
Mat3 exp_so3(const Vec3& phi);
/// Exponential map returning a unit quaternion.
Eigen::Quaterniond exp_quat(const Vec3& phi);
/// Logarithm SO(3) -> R^3, |result| in [0, pi]. Robust near angle 0 and near pi.
Vec3 log_so3(const Mat3& R);
/// Logarithm of a unit quaternion (the shorter of q and -q is used), |result| in [0, pi].
Vec3 log_quat(const Eigen::Quaterniond& q);

/// Right Jacobian Jr(phi): exp(phi + d) ~= exp(phi) exp(Jr(phi) d).
Mat3 right_jacobian(const Vec3& phi);
/// Inverse of the right Jacobian: log(exp(phi) exp(d)) ~= phi + Jr^-1(phi) d.
Mat3 right_jacobian_inv(const Vec3& phi);
/// Left Jacobian Jl(phi) = Jr(-phi): exp(phi + d) ~= exp(Jl(phi) d) exp(phi).
Mat3 left_jacobian(const Vec3& phi);
/// Inverse of the left Jacobian.
Mat3 left_jacobian_inv(const Vec3& phi);

/// R boxplus phi = R exp(phi).
Mat3 boxplus(const Mat3& R, const Vec3& phi);
/// R1 boxminus R2 = log(R2^T R1), so that R2 boxplus (R1 boxminus R2) = R1.
Vec3 boxminus(const Mat3& R1, const Mat3& R2);

/// Projects a nearly orthonormal matrix onto SO(3) (nearest rotation in Frobenius norm).
Mat3 orthonormalize(const Mat3& M);

}  // namespace liod::math
