#pragma once
/// @file so3.hpp
/// The rotation group SO(3) on Eigen: hat/vee, exp/log, the right and left Jacobians and their
/// inverses, and the right-perturbation boxplus/boxminus used by the error-state filter.
///
/// Conventions (as in Sola et al., "A micro Lie theory", arXiv 1812.01537):
///   exp(phi) = I + sin|phi|/|phi| [phi]x + (1 - cos|phi|)/|phi|^2 [phi]x^2,
///   R boxplus phi = R exp(phi)   (right, body-frame perturbation),
///   exp(phi + dphi) ~= exp(phi) exp(Jr(phi) dphi),  exp(phi + dphi) ~= exp(Jl(phi) dphi) exp(phi).
/// Every function is pure and thread-safe. Small angles use Taylor series below kSmallAngle; the
/// closed forms above it are written with half-angle identities (1 - cos t = 2 sin^2(t/2),
/// (1 + cos t) / sin t = cot(t/2)) so that no coefficient suffers cancellation just above
/// kSmallAngle or just below pi.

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
/// Inverse of the right Jacobian: log(exp(phi) exp(d)) ~= phi + Jr^-1(phi) d for |phi| < pi (the
/// matrix itself is finite for |phi| < 2 pi and exact at |phi| = pi).
Mat3 right_jacobian_inv(const Vec3& phi);
/// Left Jacobian Jl(phi) = Jr(-phi) = exp(phi) Jr(phi): exp(phi + d) ~= exp(Jl(phi) d) exp(phi).
Mat3 left_jacobian(const Vec3& phi);
/// Inverse of the left Jacobian: log(exp(d) exp(phi)) ~= phi + Jl^-1(phi) d.
Mat3 left_jacobian_inv(const Vec3& phi);

/// R boxplus phi = R exp(phi).
Mat3 boxplus(const Mat3& R, const Vec3& phi);
/// R1 boxminus R2 = log(R2^T R1), so that R2 boxplus (R1 boxminus R2) = R1.
Vec3 boxminus(const Mat3& R1, const Mat3& R2);

/// Projects a nearly orthonormal matrix onto SO(3) (nearest rotation in Frobenius norm).
Mat3 orthonormalize(const Mat3& M);

// ---- Jacobians of actions and of boxplus/boxminus ----------------------------------------------
// Naming: J_out_in is the Jacobian of `out` with respect to `in`. A rotation argument R is
// perturbed on the right, R -> R exp(d), and the Jacobian is taken with respect to d at d = 0 (Sola
// et al., arXiv 1812.01537, Sec. IV; the same convention as the error state of FAST-LIO2 / IKFoM).

/// Derivative of the rotated vector with respect to the rotation vector:
/// J_Rv_phi = d(exp(phi) v)/d(phi) = -exp(phi) [v]x Jr(phi)   (Jr of Sola et al. with the chain
/// rule). Valid for every phi (no singularity; Jr is smooth everywhere).
Mat3 exp_action_jacobian(const Vec3& phi, const Vec3& v);

/// J_Rv_R = d((R exp(d)) v)/d(d) at d = 0 = -R [v]x.
Mat3 rotation_action_jacobian(const Mat3& R, const Vec3& v);

/// J_RTv_R = d((R exp(d))^T v)/d(d) at d = 0 = [R^T v]x.
Mat3 inverse_rotation_action_jacobian(const Mat3& R, const Vec3& v);

/// Jacobians of out = R boxplus phi = R exp(phi).
struct BoxplusJacobians {
  Mat3 J_out_R;    ///< d(out boxminus out0)/d(d) for R -> R exp(d): exp(phi)^T.
  Mat3 J_out_phi;  ///< d(out boxminus out0)/d(dphi) for phi -> phi + dphi: Jr(phi).
};
/// Both Jacobians of R boxplus phi (the output is perturbed on the right as well).
BoxplusJacobians boxplus_jacobians(const Mat3& R, const Vec3& phi);

/// Jacobians of diff = R1 boxminus R2 = log(R2^T R1), with r = diff (Sola et al., Sec. IV, for the
/// right-perturbation convention). Valid for |r| < pi; at |r| = pi boxminus itself jumps.
struct BoxminusJacobians {
  Mat3 J_diff_R1;  ///< d(diff)/d(d1) for R1 -> R1 exp(d1): Jr^-1(r). The rotation block of the
                   ///< Jacobian J^kappa of FAST-LIO2's iterated update (arXiv 2107.06829).
  Mat3 J_diff_R2;  ///< d(diff)/d(d2) for R2 -> R2 exp(d2): -Jl^-1(r).
};
/// Both Jacobians of R1 boxminus R2.
BoxminusJacobians boxminus_jacobians(const Mat3& R1, const Mat3& R2);

}  // namespace liod::math
