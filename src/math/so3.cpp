#include "liod/math/so3.hpp"

#include <Eigen/SVD>
#include <cmath>

namespace liod::math {
namespace {

/// (1 - cos(theta)) / theta^2 as 2 sin^2(theta/2) / theta^2: no cancellation for small theta.
double one_minus_cos_over_theta2(double theta) {
  const double s = std::sin(0.5 * theta);
  return 2.0 * s * s / (theta * theta);
}

}  // namespace

Mat3 hat(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Vec3 vee(const Mat3& M) {
  return 0.5 * Vec3(M(2, 1) - M(1, 2), M(0, 2) - M(2, 0), M(1, 0) - M(0, 1));
}

Mat3 exp_so3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Mat3 K = hat(phi);
  double a;  // sin(theta) / theta
  double b;  // (1 - cos(theta)) / theta^2
  if (theta < kSmallAngle) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
  } else {
    a = std::sin(theta) / theta;
    b = one_minus_cos_over_theta2(theta);
  }
  return Mat3::Identity() + a * K + b * K * K;
}

Eigen::Quaterniond exp_quat(const Vec3& phi) {
  const double theta = phi.norm();
  const double half = 0.5 * theta;
  // sin(theta/2)/theta, with its series near 0.
  const double k = theta < kSmallAngle ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  Eigen::Quaterniond q(std::cos(half), k * phi.x(), k * phi.y(), k * phi.z());
  return q.normalized();
}

Vec3 log_quat(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation: angle in [0, pi]
  const Vec3 v = q.vec();
  const double s = v.norm();  // sin(theta/2)
  if (s < 0.5 * kSmallAngle) {
    // theta = 2 atan2(s, w); theta / s = 2/w (1 - s^2 / (3 w^2)) to second order.
    const double w = q.w();
    return (2.0 / w) * (1.0 - s * s / (3.0 * w * w)) * v;
  }
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * v;
}

Vec3 log_so3(const Mat3& R) {
  // Through the quaternion: Eigen's conversion (Shepperd's method) stays accurate near pi, where
  // the trace-based formula loses all precision.
  return log_quat(Eigen::Quaterniond(R));
}

Mat3 right_jacobian(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Mat3 K = hat(phi);
  double a;  // (1 - cos) / theta^2
  double b;  // (theta - sin) / theta^3
  if (theta < kSmallAngle) {
    a = 0.5 - theta2 / 24.0;
    b = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    a = one_minus_cos_over_theta2(theta);
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Mat3::Identity() - a * K + b * K * K;
}

Mat3 right_jacobian_inv(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Mat3 K = hat(phi);
  // c = 1/theta^2 - (1 + cos) / (2 theta sin) = 1/theta^2 - cot(theta/2) / (2 theta). The cot form
  // keeps full precision near pi, where 1 + cos(theta) cancels to zero in double.
  double c;
  if (theta < kSmallAngle) {
    c = 1.0 / 12.0 + theta2 / 720.0;
  } else {
    const double half = 0.5 * theta;
    c = 1.0 / theta2 - std::cos(half) / (2.0 * theta * std::sin(half));
  }
  return Mat3::Identity() + 0.5 * K + c * K * K;
}

Mat3 left_jacobian(const Vec3& phi) {
  return right_jacobian(-phi);
}

Mat3 left_jacobian_inv(const Vec3& phi) {
  return right_jacobian_inv(-phi);
}

Mat3 boxplus(const Mat3& R, const Vec3& phi) {
  return R * exp_so3(phi);
}

Vec3 boxminus(const Mat3& R1, const Mat3& R2) {
  return log_so3(R2.transpose() * R1);
}

Mat3 orthonormalize(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

Mat3 exp_action_jacobian(const Vec3& phi, const Vec3& v) {
  return -exp_so3(phi) * hat(v) * right_jacobian(phi);
}

Mat3 rotation_action_jacobian(const Mat3& R, const Vec3& v) {
  return -R * hat(v);
}

Mat3 inverse_rotation_action_jacobian(const Mat3& R, const Vec3& v) {
  return hat(R.transpose() * v);
}

BoxplusJacobians boxplus_jacobians([[maybe_unused]] const Mat3& R, const Vec3& phi) {
  return {exp_so3(phi).transpose(), right_jacobian(phi)};
}

BoxminusJacobians boxminus_jacobians(const Mat3& R1, const Mat3& R2) {
  const Vec3 r = boxminus(R1, R2);
  return {right_jacobian_inv(r), -left_jacobian_inv(r)};
}

}  // namespace liod::math
